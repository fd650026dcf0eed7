// 8-bit grey images at the library boundary (no OpenCV types in public headers), and their files.
//
// Pixel convention (DESIGN.md): pixel (column x, row y) has its centre at (x, y); the image covers
// [-0.5, width - 0.5] x [-0.5, height - 0.5].
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace legtrack::calib {

// Print resolutions are in dots per inch; a dot at `dpi` is kMetresPerInch / dpi metres.
constexpr double kMetresPerInch = 0.0254;

struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // row-major, width * height, no padding

  GrayImage() = default;
  GrayImage(int w, int h, uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<size_t>(w) * h, fill) {}
  uint8_t& at(int x, int y) { return pixels[static_cast<size_t>(y) * width + x]; }
  uint8_t at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
  bool empty() const { return pixels.empty(); }
};

enum class JpegDecoder {
  // The AprilTag library's own baseline decoder (pjpeg, luma channel), as the upstream reference
  // detections were made; falls back to OpenCV for JPEGs pjpeg cannot read (e.g. progressive).
  // Measured: decoding with OpenCV instead moves corners by up to ~0.5 px on the NASA photos.
  kAprilTag,
  // OpenCV imgcodecs (libjpeg), converted to grey with OpenCV's weights.
  kOpenCv,
};
std::string JpegDecoderToString(JpegDecoder decoder);    // "apriltag", "opencv"
// InputError naming `where`, the name and the accepted names for an unknown name.
JpegDecoder StringToJpegDecoder(const std::string& name, const std::string& where = "jpeg_decoder");

// Reads .png/.jpg/.jpeg (and anything else OpenCV reads) as grey. InputError naming the path when the
// file is missing or cannot be decoded.
GrayImage ReadGrayImage(const std::filesystem::path& path, JpegDecoder jpeg_decoder = JpegDecoder::kAprilTag);

// Writes a PNG atomically, with a pHYs chunk stating `dpi` (0: none) so that print programs reproduce
// the physical size at 100% scale.
void WritePng(const std::filesystem::path& path, const GrayImage& image, double dpi = 0);

}  // namespace legtrack::calib
