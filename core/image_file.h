// Image files of core/image.h images: the one place that reads and writes them (PNG, JPEG, PGM/PPM,
// BMP, TIFF: whatever OpenCV's imgcodecs reads), for every stage.
//
// Target legtrack::core_io, apart from legtrack::core because OpenCV's imgcodecs loads about 200
// shared libraries at process start: link it only where pixels meet files. OpenCV stays in the .cc.
// The files hold the images' bytes as they are: 3-channel images are BGR in memory and in OpenCV, so
// nothing is swapped. Every error is an InputError naming the file, what it holds or what went wrong,
// and what to do.
#pragma once

#include <filesystem>
#include <string>

#include "core/image.h"

namespace legtrack {

// Print resolutions are in dots per inch; a dot at `dpi` is kMetresPerInch / dpi metres.
constexpr double kMetresPerInch = 0.0254;

// ---------------------------------------------------------------------------------------------------
// Reading

// The channels an 8-bit image is read into.
enum class ColorMode {
  kAsStored,  // "as_stored": gray files give 1 channel, colour files 3 (BGR); alpha is dropped
  kGray,      // "gray": always 1 channel (the codec's gray: a JPEG's luma as stored, libpng's
              // 0.299 R + 0.587 G + 0.114 B for a colour PNG)
  kBgr,       // "bgr": always 3 channels (a gray file's value in all three)
};
const char* ColorModeToString(ColorMode mode);
// InputError naming `where`, the name and the accepted names for an unknown name.
ColorMode StringToColorMode(const std::string& name, const std::string& where = "");

// Reads an image file as 8 bits in `mode`; 16-bit files are scaled to 8 bits (value / 257, rounded).
// InputError naming the path when the file is missing or cannot be decoded (not an image, truncated).
ImageU8 ReadImageU8(const std::filesystem::path& path, ColorMode mode = ColorMode::kAsStored);
// The same pixels into a caller's image: decoded straight into its buffer when it already has the
// file's size and channels (no allocation: reuse one image across the frames of a sequence), else
// reshaped. On an InputError the image's contents are unspecified.
void ReadImageU8Into(const std::filesystem::path& path, ColorMode mode, ImageU8* image);

// Reads an image file exactly as stored, with no conversion: InputError naming the path, what the file
// holds and what was expected unless it holds `channels` (1 or 3) channels of 8 bits (U8) or 16 bits
// (U16). For files whose values are data (masks, ids), where a silent conversion would corrupt them.
ImageU8 ReadStoredImageU8(const std::filesystem::path& path, int channels);
ImageU16 ReadStoredImageU16(const std::filesystem::path& path, int channels = 1);

// The resolution a PNG file's pHYs chunk states, in dots per inch (its pixels per metre in x times
// kMetresPerInch); 0 when the file has no pHYs chunk or states no unit. InputError naming the path
// when the file is missing or not a PNG.
double ReadPngDpi(const std::filesystem::path& path);

// ---------------------------------------------------------------------------------------------------
// Writing

// `PngOptions::compression` for OpenCV's encoder without a level (its speed tuning: the Sub filter,
// zlib level 1, the run-length strategy). Writes other bytes than level 1, which uses libpng's adaptive
// filters and zlib's default strategy; the session frames (WriteImage), printable faces and the
// calibration's pictures use it.
constexpr int kPngOpenCvDefault = -1;

struct PngOptions {
  // zlib level 0-9 (9: smallest, slowest; 1: fast, ~2x larger than 9), or kPngOpenCvDefault.
  int compression = 1;
  // Resolution stated in a pHYs chunk (pixels per metre, rounded), so that print programs reproduce
  // the physical size at 100% scale; 0: no pHYs chunk.
  double dpi = 0;
};

// The PNG file's bytes of a lossless encoding: 8-bit gray or BGR colour by the channel count, 16-bit
// gray or colour. InputError naming `where` for a compression outside 0-9 (other than
// kPngOpenCvDefault), a negative dpi, or an empty image.
std::string EncodePng(const ImageU8& image, const PngOptions& options, const std::string& where);
std::string EncodePng(const ImageU16& image, const PngOptions& options, const std::string& where);

// Writes EncodePng's bytes atomically (encoded in memory, then core/atomic_file.h): a crash never
// leaves a truncated PNG that a rerun would trust. Creates missing folders. InputError naming the path
// on failure.
void WritePng(const std::filesystem::path& path, const ImageU8& image, const PngOptions& options = {});
void WritePng(const std::filesystem::path& path, const ImageU16& image, const PngOptions& options = {});

// Writes an 8-bit image atomically in the format its extension names: .png (lossless,
// kPngOpenCvDefault), .jpg/.jpeg (quality 95), or any other extension OpenCV encodes (.pgm/.ppm,
// .bmp, .tif). InputError naming the path on an extension OpenCV cannot encode or an unwritable folder.
void WriteImage(const std::filesystem::path& path, const ImageU8& image);

// ---------------------------------------------------------------------------------------------------
// Conversion

// `image` (8 bits, 1 or 3 channels) in `mode`: gray to BGR by copying the value, BGR to gray by
// OpenCV's cvtColor weights (0.114 B + 0.587 G + 0.299 R); unchanged when it already has the channels.
// For pixels that do not come from an image file (decoded video frames).
ImageU8 ConvertColor(ImageU8 image, ColorMode mode);
// The same into *out (reshaped, its buffer reused when the size matches); `out` is not `&image`.
void ConvertColorInto(const ImageU8& image, ColorMode mode, ImageU8* out);

}  // namespace legtrack
