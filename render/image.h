// A minimal owning image buffer for the renderer's outputs, free of OpenCV so that the rasteriser
// and its tests do not pull in imgcodecs (render/image_io.h converts to cv::Mat and writes PNGs).
//
// Layout: row-major, no padding, `data[y * width + x]`; (x, y) are integer pixel indices whose
// centres sit at the integer coordinates (x, y) of the image plane (OpenCV's convention, DESIGN.md),
// so pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5].
#pragma once

#include <cassert>
#include <cstdint>
#include <vector>

namespace legtrack::render {

// 8-bit RGB colour (in this order; render/image_io.h swaps to OpenCV's BGR).
struct Rgb8 {
  uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb8&, const Rgb8&) = default;
};

template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> data;  // width * height values, row-major

  Image() = default;
  Image(int w, int h, const T& value = T()) { Resize(w, h, value); }

  // Sets the size and fills every pixel with `value`. Keeps the vector's capacity, so a buffer
  // reused at the same or a smaller size never allocates again.
  void Resize(int w, int h, const T& value = T()) {
    assert(w >= 0 && h >= 0);
    width = w;
    height = h;
    data.assign(static_cast<size_t>(w) * static_cast<size_t>(h), value);
  }
  void Fill(const T& value) { data.assign(data.size(), value); }

  bool empty() const { return data.empty(); }
  bool Contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  size_t Index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  // Unchecked in Release (assert in Debug): the hot loops of the callers index this way.
  T& At(int x, int y) {
    assert(Contains(x, y));
    return data[Index(x, y)];
  }
  const T& At(int x, int y) const {
    assert(Contains(x, y));
    return data[Index(x, y)];
  }
  T* Row(int y) { return data.data() + static_cast<size_t>(y) * width; }
  const T* Row(int y) const { return data.data() + static_cast<size_t>(y) * width; }

  friend bool operator==(const Image&, const Image&) = default;
};

using ImageU8 = Image<uint8_t>;
using ImageU16 = Image<uint16_t>;
using ImageI32 = Image<int32_t>;
using ImageF = Image<float>;
using ImageRgb8 = Image<Rgb8>;

}  // namespace legtrack::render
