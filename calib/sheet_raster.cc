#include "calib/sheet_raster.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace legtrack {

ImageU8 RasterizeBlackRects(std::vector<SheetRect> rects, int width, int height) {
  std::sort(rects.begin(), rects.end(), [](const SheetRect& a, const SheetRect& b) { return a.y0 < b.y0; });
  ImageU8 image(width, height, 1, 255);
  std::vector<double> black(width);
  for (int v = 0; v < height; ++v) {
    std::fill(black.begin(), black.end(), 0.0);
    for (const SheetRect& r : rects) {
      if (r.y0 >= v + 1) break;
      const double cover_y = std::min<double>(r.y1, v + 1) - std::max<double>(r.y0, v);
      if (cover_y <= 0) continue;
      const int u0 = std::max(0, static_cast<int>(std::floor(r.x0)));
      const int u1 = std::min(width - 1, static_cast<int>(std::ceil(r.x1)) - 1);
      for (int u = u0; u <= u1; ++u) {
        const double cover_x = std::min<double>(r.x1, u + 1) - std::max<double>(r.x0, u);
        if (cover_x > 0) black[u] += cover_x * cover_y;  // rectangles never overlap: areas add
      }
    }
    for (int u = 0; u < width; ++u) {
      image.At(u, v) = static_cast<uint8_t>(std::lround(255.0 * (1.0 - std::clamp(black[u], 0.0, 1.0))));
    }
  }
  return image;
}

}  // namespace legtrack
