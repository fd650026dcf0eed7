// Gray image files of the calibration: reading photos (JPEG through the AprilTag library's decoder or
// OpenCV) and writing printable faces with their resolution. The images are core/image.h ImageU8 of one
// channel (the detectors' input), with its pixel convention.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/image.h"

namespace legtrack::calib {

// Print resolutions are in dots per inch; a dot at `dpi` is kMetresPerInch / dpi metres.
constexpr double kMetresPerInch = 0.0254;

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
ImageU8 ReadGrayImage(const std::filesystem::path& path, JpegDecoder jpeg_decoder = JpegDecoder::kAprilTag);

// Writes a gray (one-channel) PNG atomically, with a pHYs chunk stating `dpi` (0: none) so that print
// programs reproduce the physical size at 100% scale.
void WritePng(const std::filesystem::path& path, const ImageU8& image, double dpi = 0);

}  // namespace legtrack::calib
