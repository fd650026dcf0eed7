// Conversion of render/image.h buffers to and from OpenCV matrices, and PNG files.
//
// A separate library (legtrack::render_io) because OpenCV's imgcodecs loads about 200 shared
// libraries at process start: the rasteriser and its unit tests stay free of it.
// Colour images are RGB in render/ and BGR in OpenCV; the conversions swap the channels.
#pragma once

#include <filesystem>
#include <opencv2/core/mat.hpp>

#include "render/image.h"

namespace legtrack::render {

// Deep copies. Rgb8 <-> CV_8UC3 (BGR), uint8 <-> CV_8UC1, uint16 <-> CV_16UC1, float <-> CV_32FC1,
// int32 <-> CV_32SC1. The From* functions throw InputError when the matrix type differs.
cv::Mat ToCvMat(const ImageRgb8& image);
cv::Mat ToCvMat(const ImageU8& image);
cv::Mat ToCvMat(const ImageU16& image);
cv::Mat ToCvMat(const ImageF& image);
cv::Mat ToCvMat(const ImageI32& image);
ImageRgb8 ImageRgb8FromCvMat(const cv::Mat& mat);
ImageU8 ImageU8FromCvMat(const cv::Mat& mat);
ImageU16 ImageU16FromCvMat(const cv::Mat& mat);

// Lossless PNG, written atomically (encoded in memory, then core/atomic_file.h): a crash never leaves
// a truncated PNG that a rerun would trust. Creates missing folders. `compression` is PNG's zlib
// level 0-9 (OpenCV's default 1: fast, ~2x larger than 9). Throws InputError naming the path on
// failure.
void WritePng(const std::filesystem::path& path, const ImageRgb8& image, int compression = 1);
void WritePng(const std::filesystem::path& path, const ImageU8& image, int compression = 1);
void WritePng(const std::filesystem::path& path, const ImageU16& image, int compression = 1);

// Reads a PNG (or any format imgcodecs reads) as 8-bit RGB, 8-bit gray or 16-bit gray (no scaling:
// an 8-bit file read as 16-bit is an error). Throws InputError naming the path when the file is
// missing, undecodable, or of another channel count / depth.
ImageRgb8 ReadPngRgb8(const std::filesystem::path& path);
ImageU8 ReadPngU8(const std::filesystem::path& path);
ImageU16 ReadPngU16(const std::filesystem::path& path);

}  // namespace legtrack::render
