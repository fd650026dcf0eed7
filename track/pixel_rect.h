// A rectangle of pixels, the regions of interest of the tracker's views.
#pragma once

#include <cstddef>

namespace legtrack {

// A pixel rectangle [x0, x1) x [y0, y1) (columns, rows).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  std::size_t area() const { return empty() ? 0 : static_cast<std::size_t>(width()) * height(); }
  bool Contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  // The whole of a width x height image.
  static PixelRect Whole(int width, int height) { return {0, 0, width, height}; }
  // This rectangle grown by `margin` px on every side and clipped to a width x height image.
  PixelRect Grown(int margin, int width, int height) const;
  friend bool operator==(const PixelRect&, const PixelRect&) = default;
};

}  // namespace legtrack
