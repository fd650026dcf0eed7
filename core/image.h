// The one image type of legtrack: every stage that passes pixels around (simulated frames and their
// disturbances, session frame loading, the rasteriser, textured scenes, pictures and charts, the
// calibration detectors, and the tracker's silhouettes and distance maps) uses Image<T>, so no stage
// copies or converts pixels to hand them to the next.
//
// Conventions (DESIGN.md):
//   - Pixel (x, y) is column x, row y; its centre is at the integer coordinates (x, y) of the image
//     plane, so it covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]; (0, 0) is the top-left pixel and
//     the image covers [-0.5, width - 0.5] x [-0.5, height - 0.5].
//   - Rows are stored top to bottom without padding; the channels of a pixel are interleaved:
//     channel c of pixel (x, y) is data[(y * width + x) * channels + c].
//   - `channels` is 1 (gray, mask, depth, ids, any scalar field) or 3. Three 8-bit channels are a
//     colour image in OpenCV's B, G, R order (Bgr8 below); three float channels are a 3-vector per
//     pixel (barycentrics, linear RGB radiance), in the order the producer documents.
//   - A mask is a one-channel ImageU8 where nonzero means "in" (producers write 255).
//
// OpenCV stays out of public headers: a .cc file that needs OpenCV puts a cv::Mat header over the data
// with core/cv_view.h CvView(image), with no copy.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace legtrack {

// One 8-bit colour in OpenCV's memory order (blue, green, red), as stored in a 3-channel ImageU8
// (ImageU8::Bgr, ImageU8::SetBgr) and as colour values of specs (charts, shading, pictures).
struct Bgr8 {
  std::uint8_t b = 0, g = 0, r = 0;

  // Black. Not an aggregate on purpose: Bgr8{x, y, z} does not compile, so a colour is never written
  // in the wrong channel order; use FromRgb or Gray.
  constexpr Bgr8() = default;

  // The colour with these red, green and blue values: colour literals read in the usual RGB order.
  static constexpr Bgr8 FromRgb(std::uint8_t red, std::uint8_t green, std::uint8_t blue) {
    Bgr8 colour;
    colour.b = blue;
    colour.g = green;
    colour.r = red;
    return colour;
  }
  // All three channels `value`.
  static constexpr Bgr8 Gray(std::uint8_t value) { return FromRgb(value, value, value); }

  friend bool operator==(const Bgr8&, const Bgr8&) = default;
};
static_assert(sizeof(Bgr8) == 3 && std::is_trivially_copyable_v<Bgr8>);

template <typename T>
struct Image {
  static_assert(std::is_arithmetic_v<T>, "Image<T> holds channel values of an arithmetic type");

  int width = 0;     // pixels
  int height = 0;    // pixels
  int channels = 1;  // 1 or 3, interleaved
  std::vector<T> data;  // height * width * channels values, row-major

  Image() = default;
  // A width x height image of `channels` channels, every value `fill`. Aborts on a negative size or a
  // channel count other than 1 or 3 (a programming error). The third argument is always the channel
  // count: Image(w, h, value) with a non-int value does not compile (write Image(w, h, 1, value)).
  Image(int width_px, int height_px, int num_channels = 1, const T& fill = T()) {
    Resize(width_px, height_px, num_channels, fill);
  }
  template <typename U>
    requires(!std::is_same_v<U, int>)
  Image(int, int, U) = delete;

  // Sets the shape and every value to `fill`. Keeps the vector's capacity, so a buffer reused at the
  // same or a smaller size never allocates again.
  void Resize(int width_px, int height_px, int num_channels = 1, const T& fill = T()) {
    LEGTRACK_CHECK(width_px >= 0 && height_px >= 0 && (num_channels == 1 || num_channels == 3))
        << "image " << width_px << "x" << height_px << "x" << num_channels;
    width = width_px;
    height = height_px;
    channels = num_channels;
    data.assign(static_cast<std::size_t>(width) * height * channels, fill);
  }
  template <typename U>
    requires(!std::is_same_v<U, int>)
  void Resize(int, int, U) = delete;
  // The shape for pixels about to be overwritten: nothing changes when the image already has it (the
  // buffer and its values are kept), else Resize (allocating only when the buffer must grow).
  void Reshape(int width_px, int height_px, int num_channels = 1) {
    if (width_px != width || height_px != height || num_channels != channels || !IsValid()) {
      Resize(width_px, height_px, num_channels);
    }
  }
  // Every value `fill`; the shape stays.
  void Fill(const T& fill) { data.assign(data.size(), fill); }

  bool empty() const { return width == 0 || height == 0; }
  std::size_t NumPixels() const { return static_cast<std::size_t>(width) * height; }
  // Values per row (no padding).
  std::size_t Stride() const { return static_cast<std::size_t>(width) * channels; }
  // Whether `data` has the size the shape promises and the channel count is 1 or 3.
  bool IsValid() const {
    return width >= 0 && height >= 0 && (channels == 1 || channels == 3) &&
           data.size() == static_cast<std::size_t>(width) * height * channels;
  }
  bool SameShape(const Image& other) const {
    return width == other.width && height == other.height && channels == other.channels;
  }
  bool Contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }

  // Offset of channel c of pixel (x, y) in `data`.
  std::size_t Index(int x, int y, int c = 0) const {
    return (static_cast<std::size_t>(y) * width + x) * channels + c;
  }
  T* Row(int y) { return data.data() + static_cast<std::size_t>(y) * Stride(); }
  const T* Row(int y) const { return data.data() + static_cast<std::size_t>(y) * Stride(); }
  // The `channels` values of pixel (x, y).
  T* Pixel(int x, int y) { return data.data() + Index(x, y); }
  const T* Pixel(int x, int y) const { return data.data() + Index(x, y); }
  // Channel c of pixel (x, y). Unchecked in Release (assert in Debug): hot loops index this way.
  T& At(int x, int y, int c = 0) {
    assert(Contains(x, y) && c >= 0 && c < channels);
    return data[Index(x, y, c)];
  }
  const T& At(int x, int y, int c = 0) const {
    assert(Contains(x, y) && c >= 0 && c < channels);
    return data[Index(x, y, c)];
  }

  // The colour of pixel (x, y) of a 3-channel 8-bit image, and setting it. Unchecked like At.
  Bgr8 Bgr(int x, int y) const {
    static_assert(std::is_same_v<T, std::uint8_t>, "Bgr8 pixels are 8-bit");
    assert(channels == 3);
    const T* p = Pixel(x, y);
    Bgr8 colour;
    colour.b = p[0];
    colour.g = p[1];
    colour.r = p[2];
    return colour;
  }
  void SetBgr(int x, int y, const Bgr8& colour) {
    static_assert(std::is_same_v<T, std::uint8_t>, "Bgr8 pixels are 8-bit");
    assert(channels == 3);
    T* p = Pixel(x, y);
    p[0] = colour.b;
    p[1] = colour.g;
    p[2] = colour.r;
  }
  // Sets every pixel of a 3-channel 8-bit image to `colour`.
  void FillBgr(const Bgr8& colour) {
    static_assert(std::is_same_v<T, std::uint8_t>, "Bgr8 pixels are 8-bit");
    assert(channels == 3);
    for (std::size_t i = 0; i + 2 < data.size(); i += 3) {
      data[i] = colour.b;
      data[i + 1] = colour.g;
      data[i + 2] = colour.r;
    }
  }

  friend bool operator==(const Image&, const Image&) = default;
};

// 8-bit: gray or mask (1 channel), BGR colour (3 channels; see Bgr8).
using ImageU8 = Image<std::uint8_t>;
// 16-bit (lossless PNG of ids, raw 16-bit files).
using ImageU16 = Image<std::uint16_t>;
// 32-bit signed: triangle and segment ids (-1: none).
using ImageI32 = Image<std::int32_t>;
// float: depth, coverage, level sets, distance maps (1 channel) or 3-vectors per pixel (3 channels).
using ImageF = Image<float>;

// A 3-channel BGR image of the given size, every pixel `colour`.
inline ImageU8 MakeBgrImage(int width, int height, const Bgr8& colour = Bgr8()) {
  ImageU8 image(width, height, 3);
  image.FillBgr(colour);
  return image;
}

}  // namespace legtrack
