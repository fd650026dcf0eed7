#include "render/image_io.h"

#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace legtrack::render {
namespace {

template <typename T>
cv::Mat ToMat(const Image<T>& image, int type) {
  cv::Mat mat(image.height, image.width, type);
  for (int y = 0; y < image.height; ++y) {
    std::memcpy(mat.ptr(y), image.Row(y), sizeof(T) * image.width);
  }
  return mat;
}

template <typename T>
Image<T> FromMat(const cv::Mat& mat, int type, const char* what) {
  if (mat.type() != type) {
    ThrowInputError(what, "matrix type " + std::to_string(mat.type()) + " (" + std::to_string(mat.channels()) +
                              " channels), expected type " + std::to_string(type));
  }
  Image<T> image(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) std::memcpy(image.Row(y), mat.ptr(y), sizeof(T) * mat.cols);
  return image;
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

cv::Mat ReadMat(const std::filesystem::path& path, int flags, int expected_type, const char* expected) {
  const std::string bytes = ReadFileToString(path);  // throws InputError naming the path
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  cv::Mat mat = cv::imdecode(raw, flags);
  if (mat.empty()) ThrowInputError(path.string(), "not a decodable image");
  if (mat.type() != expected_type) {
    ThrowInputError(path.string(),
                    "image has " + std::to_string(mat.channels()) + " channel(s) of " +
                        std::to_string(8 * mat.elemSize1()) + " bits, expected " + expected);
  }
  return mat;
}

// RGB <-> BGR by hand: cv::cvtColor lives in imgproc, which this library does not otherwise need.
void SwapRedBlue(cv::Mat* mat) {
  for (int y = 0; y < mat->rows; ++y) {
    uchar* p = mat->ptr(y);
    for (int x = 0; x < mat->cols; ++x, p += 3) std::swap(p[0], p[2]);
  }
}

}  // namespace

cv::Mat ToCvMat(const ImageRgb8& image) {
  static_assert(sizeof(Rgb8) == 3);
  cv::Mat bgr = ToMat(image, CV_8UC3);
  SwapRedBlue(&bgr);
  return bgr;
}
cv::Mat ToCvMat(const ImageU8& image) { return ToMat(image, CV_8UC1); }
cv::Mat ToCvMat(const ImageU16& image) { return ToMat(image, CV_16UC1); }
cv::Mat ToCvMat(const ImageF& image) { return ToMat(image, CV_32FC1); }
cv::Mat ToCvMat(const ImageI32& image) { return ToMat(image, CV_32SC1); }

ImageRgb8 ImageRgb8FromCvMat(const cv::Mat& mat) {
  ImageRgb8 image = FromMat<Rgb8>(mat, CV_8UC3, "ImageRgb8FromCvMat");
  for (Rgb8& p : image.data) std::swap(p.r, p.b);
  return image;
}
ImageU8 ImageU8FromCvMat(const cv::Mat& mat) { return FromMat<uint8_t>(mat, CV_8UC1, "ImageU8FromCvMat"); }
ImageU16 ImageU16FromCvMat(const cv::Mat& mat) { return FromMat<uint16_t>(mat, CV_16UC1, "ImageU16FromCvMat"); }

void WritePng(const std::filesystem::path& path, const ImageRgb8& image, int compression) {
  WriteMatPng(path, ToCvMat(image), compression);
}
void WritePng(const std::filesystem::path& path, const ImageU8& image, int compression) {
  WriteMatPng(path, ToCvMat(image), compression);
}
void WritePng(const std::filesystem::path& path, const ImageU16& image, int compression) {
  WriteMatPng(path, ToCvMat(image), compression);
}

ImageRgb8 ReadPngRgb8(const std::filesystem::path& path) {
  return ImageRgb8FromCvMat(ReadMat(path, cv::IMREAD_UNCHANGED, CV_8UC3, "3 channels of 8 bits"));
}
ImageU8 ReadPngU8(const std::filesystem::path& path) {
  return ImageU8FromCvMat(ReadMat(path, cv::IMREAD_UNCHANGED, CV_8UC1, "1 channel of 8 bits"));
}
ImageU16 ReadPngU16(const std::filesystem::path& path) {
  return ImageU16FromCvMat(ReadMat(path, cv::IMREAD_UNCHANGED, CV_16UC1, "1 channel of 16 bits"));
}

}  // namespace legtrack::render
