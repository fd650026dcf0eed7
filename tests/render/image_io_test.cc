#include "render/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack::render {
namespace {

template <typename T>
Image<T> RandomImage(int w, int h, int max_value, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, max_value);
  Image<T> image(w, h);
  for (T& p : image.data) {
    if constexpr (std::is_same_v<T, Rgb8>) {
      p = Rgb8{static_cast<uint8_t>(u(rng)), static_cast<uint8_t>(u(rng)), static_cast<uint8_t>(u(rng))};
    } else {
      p = static_cast<T>(u(rng));
    }
  }
  return image;
}

TEST(RenderImageIo, PngRoundTripsAreLossless) {
  const std::filesystem::path dir = test::TempDir("png");
  const ImageRgb8 rgb = RandomImage<Rgb8>(37, 23, 255, 1);
  const ImageU8 gray = RandomImage<uint8_t>(31, 17, 255, 2);
  const ImageU16 deep = RandomImage<uint16_t>(29, 19, 65535, 3);
  WritePng(dir / "sub" / "rgb.png", rgb);
  WritePng(dir / "gray.png", gray, 9);
  WritePng(dir / "deep.png", deep);
  EXPECT_TRUE(ReadPngRgb8(dir / "sub" / "rgb.png") == rgb);
  EXPECT_TRUE(ReadPngU8(dir / "gray.png") == gray);
  EXPECT_TRUE(ReadPngU16(dir / "deep.png") == deep);
  // Wrong kind of file: a clear error, not a silent conversion.
  EXPECT_THROW(ReadPngU8(dir / "sub" / "rgb.png"), InputError);
  EXPECT_THROW(ReadPngU16(dir / "gray.png"), InputError);
  EXPECT_THROW(ReadPngRgb8(dir / "missing.png"), InputError);
  EXPECT_THROW(WritePng(dir / "bad.png", rgb, 12), InputError);
  std::filesystem::remove_all(dir);
}

TEST(RenderImageIo, CvMatIsBgrAndRowMajor) {
  ImageRgb8 rgb(3, 2, Rgb8{0, 0, 0});
  rgb.At(2, 1) = Rgb8{10, 20, 30};
  const cv::Mat mat = ToCvMat(rgb);
  ASSERT_EQ(mat.type(), CV_8UC3);
  EXPECT_EQ(mat.at<cv::Vec3b>(1, 2), cv::Vec3b(30, 20, 10));
  EXPECT_TRUE(ImageRgb8FromCvMat(mat) == rgb);
  ImageF depth(4, 3, 1.5f);
  EXPECT_EQ(ToCvMat(depth).at<float>(2, 3), 1.5f);
  EXPECT_THROW(ImageU8FromCvMat(mat), InputError);
}

}  // namespace
}  // namespace legtrack::render
