#include "render/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack::render {
namespace {

template <typename T>
Image<T> RandomImage(int w, int h, int channels, int max_value, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, max_value);
  Image<T> image(w, h, channels);
  for (T& p : image.data) p = static_cast<T>(u(rng));
  return image;
}

TEST(RenderImageIo, PngRoundTripsAreLossless) {
  const std::filesystem::path dir = test::TempDir("png");
  const ImageU8 rgb = RandomImage<uint8_t>(37, 23, 3, 255, 1);
  const ImageU8 gray = RandomImage<uint8_t>(31, 17, 1, 255, 2);
  const ImageU16 deep = RandomImage<uint16_t>(29, 19, 1, 65535, 3);
  WritePng(dir / "sub" / "rgb.png", rgb);
  WritePng(dir / "gray.png", gray, 9);
  WritePng(dir / "deep.png", deep);
  EXPECT_TRUE(ReadPngBgr8(dir / "sub" / "rgb.png") == rgb);
  EXPECT_TRUE(ReadPngU8(dir / "gray.png") == gray);
  EXPECT_TRUE(ReadPngU16(dir / "deep.png") == deep);
  // Wrong kind of file: a clear error, not a silent conversion.
  EXPECT_THROW(ReadPngU8(dir / "sub" / "rgb.png"), InputError);
  EXPECT_THROW(ReadPngU16(dir / "gray.png"), InputError);
  EXPECT_THROW(ReadPngBgr8(dir / "missing.png"), InputError);
  EXPECT_THROW(WritePng(dir / "bad.png", rgb, 12), InputError);
  std::filesystem::remove_all(dir);
}

// The file is what OpenCV reads as the same colours: BGR in memory, row-major.
TEST(RenderImageIo, PngIsBgrAndRowMajorForOpenCv) {
  const std::filesystem::path dir = test::TempDir("png_layout");
  ImageU8 rgb = MakeBgrImage(3, 2);
  rgb.SetBgr(2, 1, Bgr8::FromRgb(10, 20, 30));
  WritePng(dir / "rgb.png", rgb);
  const cv::Mat mat = cv::imread((dir / "rgb.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mat.type(), CV_8UC3);
  EXPECT_EQ(mat.at<cv::Vec3b>(1, 2), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(mat.at<cv::Vec3b>(0, 2), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(ReadPngBgr8(dir / "rgb.png").Bgr(2, 1), Bgr8::FromRgb(10, 20, 30));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace legtrack::render
