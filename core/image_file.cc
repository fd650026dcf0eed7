// Image files through OpenCV's imgcodecs: the only translation unit of the project that encodes or
// decodes image files, but for the AprilTag library's JPEG decoder of calib/image_io.cc.
#include "core/image_file.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <vector>

#include "core/atomic_file.h"
#include "core/cv_view.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/text.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

constexpr EnumName<ColorMode> kColorModeNames[] = {
    {ColorMode::kAsStored, "as_stored"},
    {ColorMode::kGray, "gray"},
    {ColorMode::kBgr, "bgr"},
};

constexpr char kPngSignature[] = "\x89PNG\r\n\x1a\n";  // 8 bytes
constexpr size_t kPngSignatureSize = 8;

// An image of the Mat's size, channels and type T, holding a copy of its pixels.
template <typename T>
Image<T> ImageOfMat(const cv::Mat& mat) {
  LEGTRACK_CHECK(mat.type() == CvTypeOf<T>(mat.channels())) << "Mat type " << mat.type();
  Image<T> image(mat.cols, mat.rows, mat.channels());
  cv::Mat header = CvView(image);
  mat.copyTo(header);  // same size and type: copies into image.data, no reallocation
  return image;
}

std::string DescribeMat(const cv::Mat& mat) {
  return CountOf(mat.channels(), "channel") + " of " + std::to_string(8 * mat.elemSize1()) + " bits";
}

// Gives a Mat the caller's pixels when it asks for exactly their shape and type (imdecode then
// decodes into them), else ordinary memory. Unlike a Mat header over the pixels, a Mat using it stays
// empty when the decoder gives up before the pixels (not an image, a truncated header). Must outlive
// the Mats it allocated for.
class PixelsAllocator : public cv::MatAllocator {
 public:
  PixelsAllocator(std::uint8_t* pixels, int rows, int cols, int type)
      : pixels_(pixels), rows_(rows), cols_(cols), type_(type) {}

  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data, size_t* step, cv::AccessFlag flags,
                         cv::UMatUsageFlags usage) const override {
    if (pixels_ == nullptr || data != nullptr || step == nullptr || dims != 2 || sizes[0] != rows_ ||
        sizes[1] != cols_ || type != type_) {
      return cv::Mat::getStdAllocator()->allocate(dims, sizes, type, data, step, flags, usage);
    }
    step[1] = CV_ELEM_SIZE(type);
    step[0] = step[1] * static_cast<size_t>(cols_);
    cv::UMatData* u = new cv::UMatData(this);
    u->data = u->origdata = pixels_;
    u->size = step[0] * static_cast<size_t>(rows_);
    return u;
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag, cv::UMatUsageFlags) const override { return u != nullptr; }
  void deallocate(cv::UMatData* u) const override { delete u; }  // the pixels stay the caller's

 private:
  std::uint8_t* pixels_;
  int rows_, cols_, type_;
};

// The file's decoded pixels with imdecode `flags` into *mat (its allocator decides where). InputError
// naming the path when the file is missing or is not a complete image.
void DecodeFileInto(const fs::path& path, int flags, cv::Mat* mat) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) ThrowInputError(path.string(), "no such image file", "Check the path");
  const std::string bytes = ReadFileToString(path);  // throws InputError naming the path
  bool decoded = false;
  if (!bytes.empty()) {
    const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    try {
      cv::imdecode(raw, flags, mat);
      decoded = !mat->empty();
    } catch (const cv::Exception&) {
    }
  }
  if (!decoded) {
    mat->release();
    ThrowInputError(path.string(), "cannot decode the image (not an image file, or truncated)",
                    "Is it a complete PNG, JPEG, PGM/PPM, BMP or TIFF file? Replace or regenerate it");
  }
}

cv::Mat DecodeFile(const fs::path& path, int flags) {
  cv::Mat mat;
  DecodeFileInto(path, flags, &mat);
  return mat;
}

// The imdecode flags of ReadImageU8: gray through the codec (a JPEG's luma as stored, not rounded
// through RGB); the EXIF orientation is never applied (IMREAD_UNCHANGED does not either): the pixels
// are the sensor's.
int ReadFlags(ColorMode mode) {
  return mode == ColorMode::kGray ? cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH | cv::IMREAD_IGNORE_ORIENTATION
                                  : cv::IMREAD_UNCHANGED;
}

// Channels of an image of `channels` channels in `mode`.
int WantedChannels(ColorMode mode, int channels) {
  return mode == ColorMode::kGray ? 1 : mode == ColorMode::kBgr ? 3 : channels;
}

// Decoded pixels as 8 bits of 1 or 3 channels: 16-bit scaled (value / 257, rounded), alpha dropped;
// InputError naming the path for other depths and gray with alpha.
void ToEightBitGrayOrBgr(const fs::path& path, ColorMode mode, cv::Mat& mat) {
  if (mat.depth() == CV_16U) {
    mat.convertTo(mat, CV_8U, 1.0 / 257.0);
  } else if (mat.depth() != CV_8U) {
    ThrowInputError(path.string(), "unsupported pixel depth (" + DescribeMat(mat) + ")",
                    "Store images as 8-bit (or 16-bit) gray or colour files");
  }
  if (mat.channels() == 4) {
    cv::cvtColor(mat, mat, mode == ColorMode::kGray ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGRA2BGR);
  } else if (mat.channels() == 2) {
    ThrowInputError(path.string(), "the image has " + DescribeMat(mat) + " (gray with alpha)",
                    "Store images as gray or colour files");
  }
}

// 8-bit pixels of 1 or 3 channels into *image in `mode` (its buffer reused when the shape matches;
// `mat` must not be a view of it).
void AssignInMode(const cv::Mat& mat, ColorMode mode, ImageU8* image) {
  const int wanted = WantedChannels(mode, mat.channels());
  image->Reshape(mat.cols, mat.rows, wanted);
  cv::Mat header = CvView(*image);
  if (wanted == mat.channels()) {
    mat.copyTo(header);  // same size and type: into image->data
  } else {
    cv::cvtColor(mat, header, wanted == 1 ? cv::COLOR_BGR2GRAY : cv::COLOR_GRAY2BGR);
  }
}

template <typename T>
Image<T> ReadStored(const fs::path& path, int channels) {
  LEGTRACK_CHECK(channels == 1 || channels == 3) << "reading " << path << " into " << channels << " channels";
  const cv::Mat mat = DecodeFile(path, cv::IMREAD_UNCHANGED);
  if (mat.type() != CvTypeOf<T>(channels)) {
    ThrowInputError(path.string(),
                    "the image has " + DescribeMat(mat) + ", expected " + CountOf(channels, "channel") +
                        " of " + std::to_string(8 * sizeof(T)) + " bits",
                    "Read a file written for this purpose (no conversion is made)");
  }
  return ImageOfMat<T>(mat);
}

void AppendBigEndian(std::string& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<char>(v >> shift));
}

uint32_t BigEndianAt(std::string_view bytes, size_t offset) {
  uint32_t v = 0;
  for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<uint8_t>(bytes[offset + i]);
  return v;
}

// The pHYs chunk stating `dpi` in pixels per metre (unit 1: metre), for both axes.
std::string PhysChunk(double dpi) {
  const uint32_t ppm = static_cast<uint32_t>(std::lround(dpi / kMetresPerInch));
  std::string chunk;
  AppendBigEndian(chunk, 9);
  chunk += "pHYs";
  AppendBigEndian(chunk, ppm);
  AppendBigEndian(chunk, ppm);
  chunk.push_back(1);
  // The chunk's CRC-32 (PNG's, zlib's) over its type and data.
  AppendBigEndian(chunk, static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(chunk.data()) + 4,
                                                     static_cast<uInt>(chunk.size() - 4))));
  return chunk;
}

std::string EncodeMatPng(const cv::Mat& mat, const PngOptions& options, const std::string& where) {
  if (options.compression != kPngOpenCvDefault && (options.compression < 0 || options.compression > 9)) {
    ThrowInputError(where, "PNG compression " + std::to_string(options.compression) + ", expected 0-9");
  }
  if (!(options.dpi >= 0) || !std::isfinite(options.dpi)) {
    ThrowInputError(where, "PNG resolution " + std::to_string(options.dpi) + " dpi, expected a positive value or 0 (none)");
  }
  std::vector<int> params;
  if (options.compression != kPngOpenCvDefault) params = {cv::IMWRITE_PNG_COMPRESSION, options.compression};
  std::vector<uchar> bytes;
  if (mat.empty() || !cv::imencode(".png", mat, bytes, params)) {
    ThrowInputError(where, "could not encode a " + std::to_string(mat.cols) + "x" + std::to_string(mat.rows) +
                               " image as PNG");
  }
  std::string png(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (options.dpi > 0) {
    // Right after IHDR (8-byte signature + 25-byte IHDR chunk): the PNG specification wants pHYs
    // before IDAT.
    png.insert(kPngSignatureSize + 25, PhysChunk(options.dpi));
  }
  return png;
}

}  // namespace

const char* ColorModeToString(ColorMode mode) { return EnumToName(kColorModeNames, mode); }

ColorMode StringToColorMode(const std::string& name, const std::string& where) {
  return EnumFromName(kColorModeNames, name, where, "colour mode");
}

// ---------------------------------------------------------------------------------------------------
// Reading

ImageU8 ReadImageU8(const fs::path& path, ColorMode mode) {
  ImageU8 image;
  ReadImageU8Into(path, mode, &image);
  return image;
}

void ReadImageU8Into(const fs::path& path, ColorMode mode, ImageU8* image) {
  LEGTRACK_CHECK(image != nullptr);
  std::uint8_t* const buffer = !image->empty() && image->IsValid() ? image->data.data() : nullptr;
  const PixelsAllocator allocator(buffer, image->height, image->width, CV_8UC(image->channels));
  cv::Mat mat;
  mat.allocator = const_cast<PixelsAllocator*>(&allocator);
  DecodeFileInto(path, ReadFlags(mode), &mat);
  mat.allocator = nullptr;  // conversions below allocate their own memory
  if (buffer != nullptr && mat.data == buffer) {
    // Decoded into the image: 8 bits of its channels, done unless `mode` wants the other count.
    if (WantedChannels(mode, mat.channels()) == mat.channels()) return;
    mat = mat.clone();
  }
  ToEightBitGrayOrBgr(path, mode, mat);
  AssignInMode(mat, mode, image);
}

ImageU8 ReadStoredImageU8(const fs::path& path, int channels) { return ReadStored<std::uint8_t>(path, channels); }
ImageU16 ReadStoredImageU16(const fs::path& path, int channels) { return ReadStored<std::uint16_t>(path, channels); }

double ReadPngDpi(const fs::path& path) {
  const std::string bytes = ReadFileToString(path);  // throws InputError naming the path
  if (bytes.size() < kPngSignatureSize || bytes.compare(0, kPngSignatureSize, kPngSignature, kPngSignatureSize) != 0) {
    ThrowInputError(path.string(), "not a PNG file (no PNG signature)", "Give a .png file");
  }
  // Chunks: 4-byte length, 4-byte type, data, 4-byte CRC; pHYs comes before the first IDAT.
  for (size_t at = kPngSignatureSize; at + 12 <= bytes.size();) {
    const uint32_t length = BigEndianAt(bytes, at);
    const std::string_view type(bytes.data() + at + 4, 4);
    if (type == "IDAT" || type == "IEND") break;
    if (type == "pHYs" && length == 9 && at + 8 + 9 <= bytes.size()) {
      const uint32_t x_pixels_per_unit = BigEndianAt(bytes, at + 8);
      const bool metres = bytes[at + 16] == 1;
      return metres ? x_pixels_per_unit * kMetresPerInch : 0.0;
    }
    at += 12 + static_cast<size_t>(length);
  }
  return 0.0;
}

// ---------------------------------------------------------------------------------------------------
// Writing

std::string EncodePng(const ImageU8& image, const PngOptions& options, const std::string& where) {
  return EncodeMatPng(CvView(image), options, where);
}
std::string EncodePng(const ImageU16& image, const PngOptions& options, const std::string& where) {
  return EncodeMatPng(CvView(image), options, where);
}

void WritePng(const fs::path& path, const ImageU8& image, const PngOptions& options) {
  WriteFileAtomically(path, EncodePng(image, options, path.string()));
}
void WritePng(const fs::path& path, const ImageU16& image, const PngOptions& options) {
  WriteFileAtomically(path, EncodePng(image, options, path.string()));
}

void WriteImage(const fs::path& path, const ImageU8& image) {
  LEGTRACK_CHECK(image.IsValid()) << "writing an invalid image to " << path;
  const std::string extension = Lower(path.extension().string());
  if (extension == ".png") {
    WritePng(path, image, {.compression = kPngOpenCvDefault});
    return;
  }
  std::vector<int> params;
  if (extension == ".jpg" || extension == ".jpeg") params = {cv::IMWRITE_JPEG_QUALITY, 95};
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = !extension.empty() && !image.empty() && cv::imencode(extension, CvView(image), bytes, params);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    ThrowInputError(path.string(), "cannot encode an image as '" + extension + "'", "Use .png (lossless) or .jpg");
  }
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// ---------------------------------------------------------------------------------------------------
// Conversion

ImageU8 ConvertColor(ImageU8 image, ColorMode mode) {
  LEGTRACK_CHECK(image.IsValid()) << "converting an invalid image";
  const int wanted = mode == ColorMode::kGray ? 1 : mode == ColorMode::kBgr ? 3 : image.channels;
  if (wanted == image.channels) return image;
  ImageU8 converted(image.width, image.height, wanted);
  cv::Mat header = CvView(converted);
  cv::cvtColor(CvView(image), header, wanted == 1 ? cv::COLOR_BGR2GRAY : cv::COLOR_GRAY2BGR);
  return converted;
}

void ConvertColorInto(const ImageU8& image, ColorMode mode, ImageU8* out) {
  LEGTRACK_CHECK(image.IsValid()) << "converting an invalid image";
  LEGTRACK_CHECK(out != &image) << "converting an image into itself";
  AssignInMode(CvView(image), mode, out);
}

}  // namespace legtrack
