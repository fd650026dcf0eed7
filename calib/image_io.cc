// Gray photos for the detectors: the AprilTag library's JPEG decoder, or core/image_file.h (the only
// path of calib/ to OpenCV's imgcodecs, which loads ~200 shared libraries at process start, so
// executables that never read or write images do not pay for it).
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <vector>

#include "calib/image.h"
#include "core/atomic_file.h"
#include "core/enum_names.h"
#include "core/error.h"

extern "C" {
#include <common/image_u8.h>
#include <common/pjpeg.h>
}

namespace legtrack {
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

std::string Hex(const std::string& bytes, size_t n) {
  std::string out;
  for (size_t i = 0; i < std::min(n, bytes.size()); ++i) {
    char b[4];
    std::snprintf(b, sizeof(b), "%s%02X", i > 0 ? " " : "", static_cast<unsigned char>(bytes[i]));
    out += b;
  }
  return out;
}

}  // namespace

namespace internal {

JpegStructure CheckJpegStructure(const std::string& bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  JpegStructure out;
  auto fail = [&](JpegStructure::Verdict verdict, std::string problem) {
    out.verdict = verdict;
    out.problem = std::move(problem);
    out.baseline = false;
    return out;
  };
  auto at = [](size_t pos) { return " (byte " + std::to_string(pos) + ")"; };
  if (n < 2 || b[0] != 0xFF || b[1] != 0xD8) {
    return fail(JpegStructure::kNotJpeg, n == 0 ? "the file is empty"
                                                : "it does not start with the JPEG start-of-image marker FF D8 "
                                                  "(its first bytes: " + Hex(bytes, 8) + ")");
  }
  out.baseline = true;  // until something pjpeg cannot take is met
  bool sof = false, sos = false;
  std::vector<int> component_ids;
  size_t pos = 2;
  while (true) {
    if (pos + 2 > n) return fail(JpegStructure::kTruncated, "the file ends before its end-of-image marker");
    if (b[pos] != 0xFF) {
      // Right after the start-of-image marker: not a JPEG's structure. Later: extraneous bytes between
      // segments, which libjpeg skips with a warning (some cameras write them); OpenCV's decoder then.
      if (pos == 2) return fail(JpegStructure::kCorrupt, "no marker where a segment should start" + at(pos));
      out.baseline = false;
      while (pos < n && b[pos] != 0xFF) ++pos;
      continue;
    }
    const unsigned char marker = b[pos + 1];
    if (marker == 0xFF) {  // fill byte: legal, but the tag library's decoder misreads it
      out.baseline = false;
      ++pos;
      continue;
    }
    pos += 2;
    if (marker == 0xD9) {
      if (!sof) return fail(JpegStructure::kCorrupt, "the end-of-image marker comes before any frame header (SOF)");
      if (!sos) return fail(JpegStructure::kCorrupt, "the image holds no scan (SOS): no pixel data");
      out.verdict = JpegStructure::kOk;
      return out;
    }
    if (marker == 0xD8) return fail(JpegStructure::kCorrupt, "a second start-of-image marker" + at(pos - 2));
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x00) {
      return fail(JpegStructure::kCorrupt, "a stray marker FF " + Hex(std::string(1, static_cast<char>(marker)), 1) + at(pos - 2));
    }
    if (pos + 2 > n) return fail(JpegStructure::kTruncated, "the file ends inside a segment header");
    const size_t length = (static_cast<size_t>(b[pos]) << 8) | b[pos + 1];
    if (length < 2) return fail(JpegStructure::kCorrupt, "a segment of length " + std::to_string(length) + at(pos));
    if (pos + length > n) return fail(JpegStructure::kTruncated, "the file ends inside a segment");
    const unsigned char* seg = b + pos + 2;
    const size_t len = length - 2;
    const bool is_sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (is_sof) {
      if (sof) return fail(JpegStructure::kCorrupt, "a second frame header (SOF)" + at(pos - 2));
      sof = true;
      if (len < 6) return fail(JpegStructure::kCorrupt, "a frame header (SOF) too short" + at(pos - 2));
      const int precision = seg[0];
      out.height = (seg[1] << 8) | seg[2];
      out.width = (seg[3] << 8) | seg[4];
      out.components = seg[5];
      if (out.components == 0) return fail(JpegStructure::kCorrupt, "its frame header (SOF) has 0 colour components");
      if (len != 6 + 3 * static_cast<size_t>(out.components)) {
        return fail(JpegStructure::kCorrupt, "its frame header (SOF) does not match its component count");
      }
      if (out.width == 0) return fail(JpegStructure::kCorrupt, "its frame header (SOF) gives a width of 0 pixels");
      for (int i = 0; i < out.components; ++i) {
        const int h = seg[7 + 3 * i] >> 4, v = seg[7 + 3 * i] & 15, tq = seg[8 + 3 * i];
        if (h < 1 || h > 4 || v < 1 || v > 4 || tq > 3) {
          return fail(JpegStructure::kCorrupt, "component " + std::to_string(i) + " of its frame header (SOF) is invalid");
        }
        component_ids.push_back(seg[6 + 3 * i]);
      }
      // The tag library decodes baseline 8-bit frames of 1-3 components with a known height only.
      if (marker != 0xC0 || precision != 8 || out.components > 3 || out.height == 0) out.baseline = false;
    } else if (marker == 0xDB) {  // DQT
      if (len % 65 != 0) {
        out.baseline = false;  // 16-bit tables (or a malformed one: OpenCV's decoder judges)
      } else {
        for (size_t k = 0; k < len; k += 65) {
          if ((seg[k] >> 4) != 0 || (seg[k] & 15) > 3) out.baseline = false;
        }
      }
    } else if (marker == 0xC4) {  // DHT
      size_t k = 0;
      while (k < len) {
        if (k + 17 > len) return fail(JpegStructure::kCorrupt, "a Huffman table (DHT) is cut short" + at(pos - 2));
        if ((seg[k] >> 4) > 1 || (seg[k] & 15) > 1) out.baseline = false;
        size_t values = 0;
        for (int j = 1; j <= 16; ++j) values += seg[k + j];
        k += 17 + values;
      }
      if (k != len) return fail(JpegStructure::kCorrupt, "a Huffman table (DHT) overruns its segment" + at(pos - 2));
    } else if (marker == 0xDD) {  // DRI
      if (len != 2) return fail(JpegStructure::kCorrupt, "a restart interval (DRI) of the wrong length" + at(pos - 2));
    } else if (marker == 0xDA) {  // SOS, then the entropy-coded data up to the next marker
      if (!sof) return fail(JpegStructure::kCorrupt, "a scan (SOS) before the frame header (SOF)" + at(pos - 2));
      if (len < 1) return fail(JpegStructure::kCorrupt, "an empty scan header (SOS)" + at(pos - 2));
      const int ns = seg[0];
      if (ns < 1 || ns > 4 || len != 4 + 2 * static_cast<size_t>(ns)) {
        return fail(JpegStructure::kCorrupt, "a malformed scan header (SOS)" + at(pos - 2));
      }
      bool has_first = false;
      for (int i = 0; i < ns; ++i) {
        const int id = seg[1 + 2 * i], tables = seg[2 + 2 * i];
        if (std::find(component_ids.begin(), component_ids.end(), id) == component_ids.end()) {
          return fail(JpegStructure::kCorrupt, "its scan (SOS) names a component the frame does not have");
        }
        has_first = has_first || id == component_ids[0];
        if ((tables >> 4) > 1 || (tables & 15) > 1) out.baseline = false;
      }
      const int ss = seg[1 + 2 * ns], se = seg[2 + 2 * ns], a = seg[3 + 2 * ns];
      if (sos || !has_first || ss != 0 || se != 63 || a != 0) out.baseline = false;  // progressive, multi-scan
      sos = true;
      size_t k = pos + length;
      while (k + 1 < n && !(b[k] == 0xFF && b[k + 1] != 0x00 && !(b[k + 1] >= 0xD0 && b[k + 1] <= 0xD7))) ++k;
      if (k + 1 >= n) return fail(JpegStructure::kTruncated, "the file ends inside its image data");
      pos = k;
      continue;
    }
    pos += length;
  }
}

}  // namespace internal

namespace {

// Baseline JPEG bytes (internal::CheckJpegStructure's `baseline`) through the AprilTag library's
// decoder; empty image when it cannot decode them.
ImageU8 DecodeWithPjpeg(std::string& bytes) {
  int error = 0;
  pjpeg_t* jpeg = pjpeg_create_from_buffer(reinterpret_cast<uint8_t*>(bytes.data()), static_cast<int>(bytes.size()), 0,
                                           &error);
  if (jpeg == nullptr) return {};
  ImageU8 image;
  if (error == 0 && jpeg->ncomponents > 0 && jpeg->components[0].data != nullptr &&
      jpeg->components[0].width >= jpeg->width && jpeg->components[0].height >= jpeg->height) {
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
  if (IsJpeg(path)) {
    // Checked before any decoder sees the bytes: the tag library's decoder asserts (aborting the
    // program) on a file that is not a JPEG.
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) ThrowInputError(path.string(), "no such image file", "Check the path");
    std::string bytes = ReadFileToString(path);
    const internal::JpegStructure jpeg = internal::CheckJpegStructure(bytes);
    const bool png = bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
    if (jpeg.verdict != internal::JpegStructure::kOk && !png) {
      ThrowInputError(path.string(), "not a readable JPEG file: " + jpeg.problem,
                      jpeg.verdict == internal::JpegStructure::kTruncated
                          ? "Copy the image again from its source (it looks cut short), or remove it"
                          : "Replace the file with the camera's image, or remove it from the camera folder");
    }
    if (!png && jpeg_decoder == JpegDecoder::kAprilTag && jpeg.baseline) {
      ImageU8 image = DecodeWithPjpeg(bytes);
      if (!image.empty()) return image;
    }
  }
  return ReadImageU8(path, ColorMode::kGray);  // InputError naming the path when missing or undecodable
}

}  // namespace legtrack
