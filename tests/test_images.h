// Image helpers shared by the tests of image files and videos.
#pragma once

#include <cstdint>

#include "core/image.h"

namespace legtrack::test {

// A BGR frame that differs from the frame of every other `index` and has texture, edges and smooth
// areas: blue a ramp along x, green along y, red an 8-pixel checkerboard of 40 and 200.
inline ImageU8 TexturedFrame(int width, int height, int index) {
  ImageU8 image(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.At(x, y, 0) = static_cast<std::uint8_t>((x + 3 * index) & 255);
      image.At(x, y, 1) = static_cast<std::uint8_t>((y * 2 + index * 17) & 255);
      image.At(x, y, 2) = ((x / 8 + y / 8 + index) % 2) ? 200 : 40;
    }
  }
  return image;
}

}  // namespace legtrack::test
