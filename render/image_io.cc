#include "render/image_io.h"

#include <cstring>
#include <type_traits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace legtrack::render {
namespace {

// The OpenCV type of an image's values and channels.
template <typename T>
int CvType(int channels) {
  if constexpr (std::is_same_v<T, uint8_t>) return CV_8UC(channels);
  if constexpr (std::is_same_v<T, uint16_t>) return CV_16UC(channels);
}

// A cv::Mat header over the image's pixels (no copy; the encoder only reads them).
template <typename T>
cv::Mat MatHeader(const Image<T>& image) {
  return cv::Mat(image.height, image.width, CvType<T>(image.channels), const_cast<T*>(image.data.data()));
}

void WriteMatPng(const std::filesystem::path& path, const cv::Mat& mat, int compression) {
  if (compression < 0 || compression > 9) {
    ThrowInputError(path.string(), "PNG compression " + std::to_string(compression) + ", expected 0-9");
  }
  std::vector<uchar> bytes;
  const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, compression};
  if (mat.empty() || !cv::imencode(".png", mat, bytes, params)) {
    ThrowInputError(path.string(), "could not encode a " + std::to_string(mat.cols) + "x" +
                                       std::to_string(mat.rows) + " image as PNG");
  }
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// Decodes the file and copies it into an image of `channels` channels of T.
template <typename T>
Image<T> ReadImage(const std::filesystem::path& path, int channels, const char* expected) {
  const std::string bytes = ReadFileToString(path);  // throws InputError naming the path
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  const cv::Mat mat = cv::imdecode(raw, cv::IMREAD_UNCHANGED);
  if (mat.empty()) ThrowInputError(path.string(), "not a decodable image");
  if (mat.type() != CvType<T>(channels)) {
    ThrowInputError(path.string(),
                    "image has " + std::to_string(mat.channels()) + " channel(s) of " +
                        std::to_string(8 * mat.elemSize1()) + " bits, expected " + expected);
  }
  Image<T> image(mat.cols, mat.rows, channels);
  cv::Mat header = MatHeader(image);
  mat.copyTo(header);  // same size and type: copies into image.data, no reallocation
  return image;
}

}  // namespace

void WritePng(const std::filesystem::path& path, const ImageU8& image, int compression) {
  WriteMatPng(path, MatHeader(image), compression);
}
void WritePng(const std::filesystem::path& path, const ImageU16& image, int compression) {
  WriteMatPng(path, MatHeader(image), compression);
}

ImageU8 ReadPngBgr8(const std::filesystem::path& path) { return ReadImage<uint8_t>(path, 3, "3 channels of 8 bits"); }
ImageU8 ReadPngU8(const std::filesystem::path& path) { return ReadImage<uint8_t>(path, 1, "1 channel of 8 bits"); }
ImageU16 ReadPngU16(const std::filesystem::path& path) { return ReadImage<uint16_t>(path, 1, "1 channel of 16 bits"); }

}  // namespace legtrack::render
