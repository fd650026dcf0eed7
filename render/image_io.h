// PNG files of core/image.h images.
//
// A separate library (legtrack::render_io) because OpenCV's imgcodecs loads about 200 shared
// libraries at process start: the rasteriser and its unit tests stay free of it. The files hold the
// images' bytes as they are: 3-channel images are BGR in memory and in OpenCV, so nothing is swapped.
#pragma once

#include <filesystem>

#include "core/image.h"

namespace legtrack::render {

// Lossless PNG (8-bit gray or BGR colour by the channel count, 16-bit gray), written atomically
// (encoded in memory, then core/atomic_file.h): a crash never leaves a truncated PNG that a rerun would
// trust. Creates missing folders. `compression` is PNG's zlib level 0-9 (OpenCV's default 1: fast,
// ~2x larger than 9). Throws InputError naming the path on failure.
void WritePng(const std::filesystem::path& path, const ImageU8& image, int compression = 1);
void WritePng(const std::filesystem::path& path, const ImageU16& image, int compression = 1);

// Reads a PNG (or any format imgcodecs reads) as 8-bit BGR (3 channels), 8-bit gray or 16-bit gray
// (no scaling: an 8-bit file read as 16-bit is an error). Throws InputError naming the path when the
// file is missing, undecodable, or of another channel count / depth.
ImageU8 ReadPngBgr8(const std::filesystem::path& path);
ImageU8 ReadPngU8(const std::filesystem::path& path);
ImageU16 ReadPngU16(const std::filesystem::path& path);

}  // namespace legtrack::render
