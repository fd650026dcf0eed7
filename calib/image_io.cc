// Gray photos for the detectors: the AprilTag library's JPEG decoder, or core/image_file.h (the only
// path of calib/ to OpenCV's imgcodecs, which loads ~200 shared libraries at process start, so
// executables that never read or write images do not pay for it).
#include <algorithm>
#include <cctype>
#include <cstring>

#include "calib/image.h"
#include "core/enum_names.h"

extern "C" {
#include <common/image_u8.h>
#include <common/pjpeg.h>
}

namespace legtrack::calib {
namespace {

constexpr EnumName<JpegDecoder> kJpegDecoderNames[] = {
    {JpegDecoder::kAprilTag, "apriltag"},
    {JpegDecoder::kOpenCv, "opencv"},
};

bool IsJpeg(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg";
}

// Baseline JPEG through the AprilTag library's decoder; empty image when it cannot decode.
ImageU8 ReadWithPjpeg(const std::filesystem::path& path) {
  int error = 0;
  pjpeg_t* jpeg = pjpeg_create_from_file(path.c_str(), 0, &error);
  if (jpeg == nullptr) return {};
  ImageU8 image;
  if (error == 0) {
    image_u8_t* u8 = pjpeg_to_u8_baseline(jpeg);
    if (u8 != nullptr) {
      image = ImageU8(u8->width, u8->height);
      for (int y = 0; y < u8->height; ++y) {
        std::memcpy(&image.At(0, y), u8->buf + static_cast<size_t>(y) * u8->stride, u8->width);
      }
      image_u8_destroy(u8);
    }
  }
  pjpeg_destroy(jpeg);
  return image;
}

}  // namespace

std::string JpegDecoderToString(JpegDecoder decoder) { return EnumToName(kJpegDecoderNames, decoder); }

JpegDecoder StringToJpegDecoder(const std::string& name, const std::string& where) {
  return EnumFromName(kJpegDecoderNames, name, where, "JPEG decoder");
}

ImageU8 ReadGrayImage(const std::filesystem::path& path, JpegDecoder jpeg_decoder) {
  if (jpeg_decoder == JpegDecoder::kAprilTag && IsJpeg(path)) {
    ImageU8 image = ReadWithPjpeg(path);
    if (!image.empty()) return image;
  }
  return ReadImageU8(path, ColorMode::kGray);  // InputError naming the path when missing or undecodable
}

}  // namespace legtrack::calib
