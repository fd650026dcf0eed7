// A small 8-bit image type shared by the stages that pass pixels around without OpenCV in their
// public headers (disturbances, session frame loading). OpenCV stays inside the .cc files: a cv::Mat
// header over `data` is `cv::Mat(height, width, CV_8UC(channels), data.data())`.
//
// Conventions (DESIGN.md): pixel (x, y) is column x, row y, its centre at integer coordinates, (0, 0)
// the top-left pixel. Rows are stored top to bottom without padding, channels interleaved; three
// channels are in OpenCV's B, G, R order. A mask is a one-channel image where nonzero means "in".
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/error.h"

namespace legtrack {

struct ImageU8 {
  int width = 0;     // pixels
  int height = 0;    // pixels
  int channels = 1;  // 1 (gray or mask) or 3 (BGR)
  std::vector<std::uint8_t> data;  // height * width * channels bytes, row-major, interleaved

  ImageU8() = default;
  // A width x height image of `channels` channels, every byte set to `fill`. Aborts on a negative
  // size or a channel count other than 1 or 3 (a programming error).
  ImageU8(int width_px, int height_px, int num_channels, std::uint8_t fill = 0)
      : width(width_px), height(height_px), channels(num_channels) {
    LEGTRACK_CHECK(width >= 0 && height >= 0 && (channels == 1 || channels == 3))
        << "image " << width << "x" << height << "x" << channels;
    data.assign(static_cast<std::size_t>(width) * height * channels, fill);
  }

  bool empty() const { return width == 0 || height == 0; }
  std::size_t NumPixels() const { return static_cast<std::size_t>(width) * height; }
  // Bytes per row (no padding).
  std::size_t Stride() const { return static_cast<std::size_t>(width) * channels; }
  // Whether `data` has the size the shape promises and the channel count is 1 or 3.
  bool IsValid() const {
    return width >= 0 && height >= 0 && (channels == 1 || channels == 3) &&
           data.size() == static_cast<std::size_t>(width) * height * channels;
  }
  bool SameShape(const ImageU8& other) const {
    return width == other.width && height == other.height && channels == other.channels;
  }

  std::uint8_t* Row(int y) { return data.data() + static_cast<std::size_t>(y) * Stride(); }
  const std::uint8_t* Row(int y) const { return data.data() + static_cast<std::size_t>(y) * Stride(); }
  // Channel c of pixel (x, y); unchecked.
  std::uint8_t& At(int x, int y, int c = 0) { return Row(y)[static_cast<std::size_t>(x) * channels + c]; }
  std::uint8_t At(int x, int y, int c = 0) const {
    return Row(y)[static_cast<std::size_t>(x) * channels + c];
  }

  bool operator==(const ImageU8& other) const = default;
};

}  // namespace legtrack
