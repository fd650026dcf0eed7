// Gray image files of the calibration: reading photos as the detectors' input (core/image.h ImageU8 of
// one channel, with its pixel convention), with the AprilTag library's own JPEG decoder for the
// comparison with upstream reference detections. Every other image file goes through
// core/image_file.h (legtrack::core_io), which this builds on.
#pragma once

#include <filesystem>
#include <string>

#include "core/image.h"
#include "core/image_file.h"

namespace legtrack {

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
// the file is missing or cannot be decoded. A .jpg/.jpeg file's structure is checked first
// (internal::CheckJpegStructure; a PNG named .jpg is read as a PNG): a file that is not a JPEG, is cut
// short or whose headers are malformed is an InputError naming the file and the problem, and only a
// baseline JPEG the check passed goes to the AprilTag library's decoder (which aborts the program on
// bytes it does not expect).
ImageU8 ReadGrayImage(const std::filesystem::path& path, JpegDecoder jpeg_decoder = JpegDecoder::kAprilTag);

namespace internal {
// The marker structure of a JPEG file's bytes: start-of-image, segments whose lengths fit, one frame
// header (SOF) with > 0 components and a width > 0, Huffman tables within their segments, a scan (SOS)
// naming the frame's components, its data, and the end-of-image marker.
struct JpegStructure {
  enum Verdict { kOk, kNotJpeg, kTruncated, kCorrupt };
  Verdict verdict = kOk;
  std::string problem;    // for messages: what is wrong, where (byte offset)
  // A baseline 8-bit JPEG of 1-3 components in one scan: what the AprilTag library's decoder reads
  // safely (others, e.g. progressive, go to OpenCV's decoder).
  bool baseline = false;
  int width = 0, height = 0, components = 0;
};
JpegStructure CheckJpegStructure(const std::string& bytes);
}  // namespace internal

}  // namespace legtrack
