// Image files. The only translation unit of calib/ that uses OpenCV's imgcodecs (it loads ~200 shared
// libraries at process start), so executables that never read or write images do not pay for it.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "calib/image.h"
#include "core/atomic_file.h"
#include "core/enum_names.h"
#include "core/error.h"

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

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0xffffffffu) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xff] ^ (crc >> 8);
  return crc;
}

void AppendBigEndian(std::vector<uint8_t>& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<uint8_t>(v >> shift));
}

}  // namespace

std::string JpegDecoderToString(JpegDecoder decoder) { return EnumToName(kJpegDecoderNames, decoder); }

JpegDecoder StringToJpegDecoder(const std::string& name, const std::string& where) {
  return EnumFromName(kJpegDecoderNames, name, where, "JPEG decoder");
}

ImageU8 ReadGrayImage(const std::filesystem::path& path, JpegDecoder jpeg_decoder) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    ThrowInputError(path.string(), "image file not found or not a regular file");
  }
  if (jpeg_decoder == JpegDecoder::kAprilTag && IsJpeg(path)) {
    ImageU8 image = ReadWithPjpeg(path);
    if (!image.empty()) return image;
  }
  cv::Mat mat = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (mat.empty() || mat.type() != CV_8UC1) {
    ThrowInputError(path.string(), "cannot decode the image",
                    "Is it a readable PNG or JPEG? Remove or replace the file");
  }
  ImageU8 image(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) std::memcpy(&image.At(0, y), mat.ptr<uint8_t>(y), mat.cols);
  return image;
}

void WritePng(const std::filesystem::path& path, const ImageU8& image, double dpi) {
  LEGTRACK_CHECK(!image.empty() && image.channels == 1) << "empty or not a gray image for " << path;
  const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data.data()));
  std::vector<uint8_t> png;
  LEGTRACK_CHECK(cv::imencode(".png", mat, png)) << "PNG encoding failed for " << path;
  if (dpi > 0) {
    // pHYs: pixels per metre in x and y, unit 1 (metre); inserted right after IHDR (8-byte
    // signature + 25-byte IHDR chunk), where the PNG specification requires it before IDAT.
    const uint32_t ppm = static_cast<uint32_t>(std::lround(dpi / kMetresPerInch));
    std::vector<uint8_t> chunk;
    AppendBigEndian(chunk, 9);
    const size_t type_start = chunk.size();
    for (char c : std::string("pHYs")) chunk.push_back(static_cast<uint8_t>(c));
    AppendBigEndian(chunk, ppm);
    AppendBigEndian(chunk, ppm);
    chunk.push_back(1);
    AppendBigEndian(chunk, Crc32(chunk.data() + type_start, chunk.size() - type_start) ^ 0xffffffffu);
    png.insert(png.begin() + 33, chunk.begin(), chunk.end());
  }
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace legtrack::calib
