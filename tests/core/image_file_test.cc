#include "core/image_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/cv_view.h"
#include "core/error.h"
#include "tests/test_images.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
using ::legtrack::test::ErrorOf;
using ::legtrack::test::ReadBytes;
using ::legtrack::test::TempDir;
using ::legtrack::test::TexturedFrame;
using ::legtrack::test::WriteBytes;
using ::testing::HasSubstr;

template <typename T>
Image<T> RandomImage(int w, int h, int channels, int max_value, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, max_value);
  Image<T> image(w, h, channels);
  for (T& p : image.data) p = static_cast<T>(u(rng));
  return image;
}

std::string OpenCvPng(const cv::Mat& mat, const std::vector<int>& params) {
  std::vector<uchar> bytes;
  EXPECT_TRUE(cv::imencode(".png", mat, bytes, params));
  return std::string(bytes.begin(), bytes.end());
}

cv::Mat AsMat(const ImageU8& image) { return CvView(image); }

// Files left in `dir` (no temporary files of failed atomic writes).
int NumFiles(const fs::path& dir) {
  int n = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) n += entry.is_regular_file();
  return n;
}

TEST(ImageFile, PngRoundTripsAreLosslessForEveryDepthChannelCountAndCompression) {
  const fs::path dir = TempDir("png_round_trip");
  for (int channels : {1, 3}) {
    const ImageU8 u8 = RandomImage<uint8_t>(37, 23, channels, 255, 1 + channels);
    const ImageU16 u16 = RandomImage<uint16_t>(29, 19, channels, 65535, 3 + channels);
    for (int compression : {kPngOpenCvDefault, 0, 1, 6, 9}) {
      SCOPED_TRACE("channels " + std::to_string(channels) + ", compression " + std::to_string(compression));
      const std::string tag = std::to_string(channels) + "_" + std::to_string(compression);
      WritePng(dir / "sub" / ("u8_" + tag + ".png"), u8, {.compression = compression});
      WritePng(dir / ("u16_" + tag + ".png"), u16, {.compression = compression});
      EXPECT_EQ(ReadStoredImageU8(dir / "sub" / ("u8_" + tag + ".png"), channels), u8);
      EXPECT_EQ(ReadStoredImageU16(dir / ("u16_" + tag + ".png"), channels), u16);
      EXPECT_EQ(ReadImageU8(dir / "sub" / ("u8_" + tag + ".png")), u8);  // as stored
    }
  }
  // Every other lossless format WriteImage chooses by extension reads back exactly, gray and colour.
  const ImageU8 colour = RandomImage<uint8_t>(21, 13, 3, 255, 7);
  const ImageU8 gray = RandomImage<uint8_t>(21, 13, 1, 255, 8);
  for (const char* extension : {".png", ".PNG", ".bmp", ".tif"}) {
    WriteImage(dir / (std::string("c") + extension), colour);
    WriteImage(dir / (std::string("g") + extension), gray);
    EXPECT_EQ(ReadImageU8(dir / (std::string("c") + extension)), colour) << extension;
    EXPECT_EQ(ReadImageU8(dir / (std::string("g") + extension)), gray) << extension;
  }
  WriteImage(dir / "c.ppm", colour);
  WriteImage(dir / "g.pgm", gray);
  EXPECT_EQ(ReadImageU8(dir / "c.ppm"), colour);
  EXPECT_EQ(ReadImageU8(dir / "g.pgm"), gray);
  fs::remove_all(dir);
}

// The encodings are OpenCV's, byte for byte: the session frames (WriteImage .png), the printable faces
// and the calibration pictures use its encoder without a level, the other PNGs a zlib level. A change
// here changes every simulated session's files.
TEST(ImageFile, PngBytesAreOpenCvsEncodings) {
  const ImageU8 frame = TexturedFrame(64, 48, 3);
  EXPECT_EQ(EncodePng(frame, {.compression = kPngOpenCvDefault}, "frame"), OpenCvPng(AsMat(frame), {}));
  EXPECT_EQ(EncodePng(frame, {}, "frame"), OpenCvPng(AsMat(frame), {cv::IMWRITE_PNG_COMPRESSION, 1}));
  EXPECT_EQ(EncodePng(frame, {.compression = 6}, "frame"), OpenCvPng(AsMat(frame), {cv::IMWRITE_PNG_COMPRESSION, 6}));
  // The two fast settings are different encodings of the same pixels.
  EXPECT_NE(EncodePng(frame, {.compression = kPngOpenCvDefault}, "frame"), EncodePng(frame, {}, "frame"));

  const fs::path dir = TempDir("png_bytes");
  WriteImage(dir / "frame.png", frame);
  EXPECT_EQ(ReadBytes(dir / "frame.png"), OpenCvPng(AsMat(frame), {}));
  WritePng(dir / "frame1.png", frame);
  EXPECT_EQ(ReadBytes(dir / "frame1.png"), EncodePng(frame, {}, "frame"));
  fs::remove_all(dir);
}

// The file is what OpenCV reads as the same colours: BGR in memory, row-major.
TEST(ImageFile, PngIsBgrAndRowMajorForOpenCv) {
  const fs::path dir = TempDir("png_layout");
  ImageU8 rgb = MakeBgrImage(3, 2);
  rgb.SetBgr(2, 1, Bgr8::FromRgb(10, 20, 30));
  WritePng(dir / "rgb.png", rgb);
  const cv::Mat mat = cv::imread((dir / "rgb.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mat.type(), CV_8UC3);
  EXPECT_EQ(mat.at<cv::Vec3b>(1, 2), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(mat.at<cv::Vec3b>(0, 2), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(ReadStoredImageU8(dir / "rgb.png", 3).Bgr(2, 1), Bgr8::FromRgb(10, 20, 30));
  fs::remove_all(dir);
}

TEST(ImageFile, ColourModesConvertGrayAndColour) {
  const fs::path dir = TempDir("colour_modes");
  const ImageU8 colour = TexturedFrame(64, 48, 3);
  WriteImage(dir / "c.png", colour);
  EXPECT_EQ(ReadImageU8(dir / "c.png", ColorMode::kBgr), colour);
  const ImageU8 gray_of_colour = ReadImageU8(dir / "c.png", ColorMode::kGray);
  ASSERT_EQ(gray_of_colour.channels, 1);
  for (const auto& [x, y] : {std::pair{5, 7}, std::pair{40, 30}, std::pair{63, 47}}) {
    // The luma weights 0.114 B + 0.587 G + 0.299 R.
    const double expected = 0.114 * colour.At(x, y, 0) + 0.587 * colour.At(x, y, 1) + 0.299 * colour.At(x, y, 2);
    EXPECT_NEAR(gray_of_colour.At(x, y), expected, 1.0) << x << ", " << y;
  }
  // Decoded video frames are converted by ConvertColor, with OpenCV's cvtColor weights: also within
  // one level of the codec's gray.
  const ImageU8 converted = ConvertColor(colour, ColorMode::kGray);
  ASSERT_TRUE(converted.SameShape(gray_of_colour));
  for (size_t i = 0; i < converted.data.size(); ++i) {
    ASSERT_NEAR(converted.data[i], gray_of_colour.data[i], 1) << "value " << i;
  }
  EXPECT_EQ(ConvertColor(colour, ColorMode::kAsStored), colour);

  ImageU8 gray(31, 17, 1);
  for (size_t i = 0; i < gray.data.size(); ++i) gray.data[i] = static_cast<std::uint8_t>(i * 7);
  WriteImage(dir / "g.png", gray);
  EXPECT_EQ(ReadImageU8(dir / "g.png", ColorMode::kGray), gray);
  const ImageU8 as_bgr = ReadImageU8(dir / "g.png", ColorMode::kBgr);
  ASSERT_EQ(as_bgr.channels, 3);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(as_bgr.At(4, 3, c), gray.At(4, 3));
  EXPECT_EQ(ConvertColor(gray, ColorMode::kBgr), as_bgr);

  // 16-bit files read as 8 bits are scaled by 1/257, rounded.
  ImageU16 deep(3, 1, 1);
  deep.data = {0, 257 * 100 + 128, 65535};
  WritePng(dir / "deep.png", deep);
  EXPECT_EQ(ReadImageU8(dir / "deep.png").data, (std::vector<std::uint8_t>{0, 100, 255}));
  EXPECT_EQ(ReadImageU8(dir / "deep.png", ColorMode::kGray).data, (std::vector<std::uint8_t>{0, 100, 255}));

  // An alpha channel is dropped.
  cv::Mat bgra(2, 2, CV_8UC4, cv::Scalar(10, 20, 30, 128));
  ASSERT_TRUE(cv::imwrite((dir / "alpha.png").string(), bgra));
  const ImageU8 no_alpha = ReadImageU8(dir / "alpha.png");
  ASSERT_EQ(no_alpha.channels, 3);
  EXPECT_EQ(no_alpha.Bgr(1, 1), Bgr8::FromRgb(30, 20, 10));
  fs::remove_all(dir);
}

TEST(ImageFile, ReadIntoGivesReadImageU8sPixelsAndReusesAMatchingBuffer) {
  const fs::path dir = TempDir("read_into");
  WriteImage(dir / "c.png", TexturedFrame(64, 48, 3));
  WriteImage(dir / "c2.png", TexturedFrame(64, 48, 4));
  ImageU8 gray(64, 48, 1);
  for (size_t i = 0; i < gray.data.size(); ++i) gray.data[i] = static_cast<std::uint8_t>(i * 7);
  WriteImage(dir / "g.png", gray);
  ImageU16 deep(3, 1, 1);
  deep.data = {0, 257 * 100 + 128, 65535};
  WritePng(dir / "deep.png", deep);
  ASSERT_TRUE(cv::imwrite((dir / "alpha.png").string(), cv::Mat(2, 2, CV_8UC4, cv::Scalar(10, 20, 30, 128))));
  for (const ColorMode mode : {ColorMode::kAsStored, ColorMode::kGray, ColorMode::kBgr}) {
    for (const char* name : {"c.png", "g.png", "deep.png", "alpha.png"}) {
      SCOPED_TRACE(std::string(name) + " " + ColorModeToString(mode));
      const ImageU8 expected = ReadImageU8(dir / name, mode);
      for (const ImageU8& start : {ImageU8(), ImageU8(5, 3, 1), ImageU8(64, 48, 1), ImageU8(64, 48, 3)}) {
        ImageU8 image = start;
        ReadImageU8Into(dir / name, mode, &image);
        EXPECT_EQ(image, expected);
      }
    }
  }
  // A second file of the same shape decodes into the same buffer.
  ImageU8 image;
  ReadImageU8Into(dir / "c.png", ColorMode::kAsStored, &image);
  const std::uint8_t* const buffer = image.data.data();
  ReadImageU8Into(dir / "c2.png", ColorMode::kAsStored, &image);
  EXPECT_EQ(image.data.data(), buffer);
  EXPECT_EQ(image, TexturedFrame(64, 48, 4));
  ImageU8 converted(64, 48, 1);
  const std::uint8_t* const converted_buffer = converted.data.data();
  ConvertColorInto(TexturedFrame(64, 48, 4), ColorMode::kGray, &converted);
  EXPECT_EQ(converted.data.data(), converted_buffer);
  EXPECT_EQ(converted, ConvertColor(TexturedFrame(64, 48, 4), ColorMode::kGray));
  EXPECT_THAT(ErrorOf([&] { ReadImageU8Into(dir / "absent.png", ColorMode::kGray, &image); }),
              HasSubstr("absent.png: no such image file"));
  // A file the decoder gives up on before the pixels is an error, not the previous frame again.
  WriteBytes(dir / "text.png", "not an image");
  WriteBytes(dir / "head.png", ReadBytes(dir / "c.png").substr(0, 20));
  for (const char* name : {"text.png", "head.png"}) {
    ImageU8 reused = TexturedFrame(64, 48, 4);
    EXPECT_THAT(ErrorOf([&] { ReadImageU8Into(dir / name, ColorMode::kAsStored, &reused); }),
                HasSubstr(std::string(name) + ": cannot decode the image")) << name;
  }
  fs::remove_all(dir);
}

TEST(ImageFile, JpegIsWrittenAtQuality95AndReadInEveryMode) {
  const fs::path dir = TempDir("jpeg");
  const ImageU8 colour = TexturedFrame(64, 48, 5);
  WriteImage(dir / "c.jpg", colour);
  std::vector<uchar> expected;
  ASSERT_TRUE(cv::imencode(".jpg", AsMat(colour), expected, {cv::IMWRITE_JPEG_QUALITY, 95}));
  EXPECT_EQ(ReadBytes(dir / "c.jpg"), std::string(expected.begin(), expected.end()));
  const ImageU8 read = ReadImageU8(dir / "c.jpg");
  ASSERT_TRUE(read.SameShape(colour));
  // Gray is the JPEG's luma: within a few levels of the weights applied to the decoded colours.
  const ImageU8 gray = ReadImageU8(dir / "c.jpg", ColorMode::kGray);
  const ImageU8 from_colour = ConvertColor(read, ColorMode::kGray);
  ASSERT_TRUE(gray.SameShape(from_colour));
  for (size_t i = 0; i < gray.data.size(); ++i) ASSERT_NEAR(gray.data[i], from_colour.data[i], 3) << "value " << i;
  fs::remove_all(dir);
}

TEST(ImageFile, DpiIsWrittenAsPhysAndReadBack) {
  const fs::path dir = TempDir("dpi");
  const ImageU8 face = RandomImage<uint8_t>(40, 30, 1, 255, 11);
  WritePng(dir / "face300.png", face, {.compression = kPngOpenCvDefault, .dpi = 300});
  WritePng(dir / "face600.png", face, {.dpi = 600});
  WritePng(dir / "plain.png", face);
  // 300 dpi is 11811.02 pixels per metre, stored rounded: 11811, i.e. 299.9994 dpi.
  EXPECT_NEAR(ReadPngDpi(dir / "face300.png"), 300.0, 0.5 * kMetresPerInch);
  EXPECT_NEAR(ReadPngDpi(dir / "face600.png"), 600.0, 0.5 * kMetresPerInch);
  EXPECT_EQ(ReadPngDpi(dir / "plain.png"), 0.0);
  // The chunk itself, right after IHDR: length 9, "pHYs", 11811 px/m in x and y, unit 1 (metre), and
  // its CRC-32, 0x78a53f76 (Python's zlib.crc32 of type and data; the bytes the hand-written CRC
  // table wrote before zlib's crc32 replaced it).
  const std::string bytes = ReadBytes(dir / "face300.png");
  const std::string expected_chunk("\x00\x00\x00\x09pHYs\x00\x00\x2e\x23\x00\x00\x2e\x23\x01\x78\xa5\x3f\x76", 21);
  EXPECT_EQ(bytes.substr(33, 21), expected_chunk);
  // The rest is the encoding without the chunk, and libpng (through OpenCV) reads the pixels back.
  EXPECT_EQ(bytes.substr(0, 33) + bytes.substr(54), EncodePng(face, {.compression = kPngOpenCvDefault}, "face"));
  EXPECT_EQ(ReadStoredImageU8(dir / "face300.png", 1), face);
  EXPECT_EQ(ReadStoredImageU8(dir / "face600.png", 1), face);

  EXPECT_THAT(ErrorOf([&] { ReadPngDpi(dir / "absent.png"); }), HasSubstr("absent.png"));
  WriteImage(dir / "face.bmp", face);
  EXPECT_THAT(ErrorOf([&] { ReadPngDpi(dir / "face.bmp"); }), HasSubstr("face.bmp: not a PNG file"));
  EXPECT_THAT(ErrorOf([&] { WritePng(dir / "bad.png", face, {.dpi = -1}); }), HasSubstr("bad.png: PNG resolution"));
  fs::remove_all(dir);
}

TEST(ImageFile, UnreadableFilesAreErrorsNamingTheFile) {
  const fs::path dir = TempDir("unreadable");
  EXPECT_THAT(ErrorOf([&] { ReadImageU8(dir / "absent.png"); }), HasSubstr("absent.png: no such image file"));
  EXPECT_THAT(ErrorOf([&] { ReadStoredImageU16(dir / "absent.png"); }), HasSubstr("absent.png: no such image file"));
  EXPECT_THAT(ErrorOf([&] { ReadImageU8(dir); }), HasSubstr("no such image file"));
  WriteBytes(dir / "junk.png", "not a png");
  WriteBytes(dir / "empty.jpg", "");
  for (const char* name : {"junk.png", "empty.jpg"}) {
    const std::string error = ErrorOf([&] { ReadImageU8(dir / name, ColorMode::kGray); });
    EXPECT_THAT(error, HasSubstr((dir / name).string() + ": cannot decode the image"));
    EXPECT_THAT(error, HasSubstr("Replace or regenerate it"));
    EXPECT_THAT(ErrorOf([&] { ReadStoredImageU8(dir / name, 1); }), HasSubstr(std::string(name) + ": cannot decode"));
  }
  // A file of another kind read exactly as stored: what it holds and what was expected.
  WritePng(dir / "colour.png", RandomImage<uint8_t>(5, 4, 3, 255, 1));
  WritePng(dir / "deep.png", RandomImage<uint16_t>(5, 4, 1, 65535, 2));
  EXPECT_THAT(ErrorOf([&] { ReadStoredImageU8(dir / "colour.png", 1); }),
              HasSubstr("colour.png: the image has 3 channels of 8 bits, expected 1 channel of 8 bits"));
  EXPECT_THAT(ErrorOf([&] { ReadStoredImageU8(dir / "deep.png", 1); }),
              HasSubstr("deep.png: the image has 1 channel of 16 bits, expected 1 channel of 8 bits"));
  EXPECT_THAT(ErrorOf([&] { ReadStoredImageU16(dir / "colour.png"); }),
              HasSubstr("colour.png: the image has 3 channels of 8 bits, expected 1 channel of 16 bits"));
  fs::remove_all(dir);
}

// A PNG cut short (a crashed writer without atomic output, a partial copy) is an error naming the
// file, never a partly decoded image.
TEST(ImageFile, TruncatedPngIsAnErrorNamingTheFile) {
  const fs::path dir = TempDir("truncated");
  const ImageU8 frame = RandomImage<uint8_t>(64, 48, 3, 255, 5);  // noise: the IDAT spans most of the file
  WritePng(dir / "whole.png", frame);
  const std::string bytes = ReadBytes(dir / "whole.png");
  ASSERT_GT(bytes.size(), 1000u);
  for (const size_t size : {bytes.size() / 2, bytes.size() - 13, size_t{40}, size_t{8}}) {
    SCOPED_TRACE("cut to " + std::to_string(size) + " of " + std::to_string(bytes.size()) + " bytes");
    WriteBytes(dir / "cut.png", bytes.substr(0, size));
    EXPECT_THAT(ErrorOf([&] { ReadImageU8(dir / "cut.png"); }), HasSubstr("cut.png: cannot decode the image"));
    EXPECT_THAT(ErrorOf([&] { ReadStoredImageU8(dir / "cut.png", 3); }), HasSubstr("cut.png: cannot decode the image"));
  }
  fs::remove_all(dir);
}

TEST(ImageFile, WriteErrorsNameThePathAndLeaveNoFile) {
  const fs::path dir = TempDir("write_errors");
  const ImageU8 image(4, 4, 1);
  EXPECT_THAT(ErrorOf([&] { WritePng(dir / "bad.png", image, {.compression = 12}); }),
              HasSubstr("bad.png: PNG compression 12, expected 0-9"));
  EXPECT_THAT(ErrorOf([&] { WritePng(dir / "empty.png", ImageU8()); }), HasSubstr("empty.png: could not encode"));
  EXPECT_THAT(ErrorOf([&] { WriteImage(dir / "x.unknownext", image); }),
              HasSubstr("x.unknownext: cannot encode an image as '.unknownext'"));
  EXPECT_THAT(ErrorOf([&] { WriteImage(dir / "noextension", image); }), HasSubstr("noextension: cannot encode"));
  EXPECT_EQ(NumFiles(dir), 0);
  // An unwritable destination (its folder is a file).
  WriteBytes(dir / "file", "x");
  EXPECT_THAT(ErrorOf([&] { WritePng(dir / "file" / "a.png", image); }), HasSubstr("file"));
  EXPECT_EQ(NumFiles(dir), 1);
  EXPECT_THAT(ErrorOf([&] { StringToColorMode("rgb", "--colour"); }),
              HasSubstr("--colour: unknown colour mode 'rgb'. Use one of: as_stored, gray, bgr"));
  EXPECT_EQ(StringToColorMode(ColorModeToString(ColorMode::kGray)), ColorMode::kGray);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace legtrack
