// Gray image files of the calibration: reading photos as the detectors' input (core/image.h ImageU8 of
// one channel, with its pixel convention), with the AprilTag library's own JPEG decoder for the
// comparison with upstream reference detections. Every other image file goes through
// core/image_file.h (legtrack::core_io), which this builds on.
#pragma once

#include <filesystem>
#include <string>

#include "core/image.h"
#include "core/image_file.h"

namespace legtrack::calib {

enum class JpegDecoder {
  // The AprilTag library's own baseline decoder (pjpeg, luma channel), as the upstream reference
  // detections were made; falls back to OpenCV for JPEGs pjpeg cannot read (e.g. progressive).
  // Measured: decoding with OpenCV instead moves corners by up to ~0.5 px on the NASA photos.
  kAprilTag,
  // OpenCV imgcodecs (libjpeg's luma), through core/image_file.h ReadImageU8 in ColorMode::kGray.
  kOpenCv,
};
std::string JpegDecoderToString(JpegDecoder decoder);    // "apriltag", "opencv"
// InputError naming `where`, the name and the accepted names for an unknown name.
JpegDecoder StringToJpegDecoder(const std::string& name, const std::string& where = "jpeg_decoder");

// Reads .png/.jpg/.jpeg (and anything else core/image_file.h reads) as gray: JPEGs through
// `jpeg_decoder`, everything else ReadImageU8(path, ColorMode::kGray). InputError naming the path when
// the file is missing or cannot be decoded.
ImageU8 ReadGrayImage(const std::filesystem::path& path, JpegDecoder jpeg_decoder = JpegDecoder::kAprilTag);

}  // namespace legtrack::calib
