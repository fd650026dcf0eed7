#include "core/image.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/cv_view.h"

namespace legtrack {
namespace {

TEST(Image, ChannelsAreInterleavedRowMajor) {
  ImageF image(4, 3, 3, 0.0f);
  ASSERT_TRUE(image.IsValid());
  EXPECT_EQ(image.data.size(), 4u * 3u * 3u);
  EXPECT_EQ(image.Stride(), 12u);
  image.At(2, 1, 2) = 7.0f;
  EXPECT_EQ(image.Index(2, 1, 2), (1u * 4u + 2u) * 3u + 2u);
  EXPECT_EQ(image.data[image.Index(2, 1, 2)], 7.0f);
  EXPECT_EQ(image.Pixel(2, 1)[2], 7.0f);
  EXPECT_EQ(image.Row(1)[2 * 3 + 2], 7.0f);
  EXPECT_EQ(ImageI32(5, 2, 1, -1).data, std::vector<int32_t>(10, -1));
  EXPECT_TRUE(ImageU8(0, 7).empty());
  EXPECT_FALSE(ImageU8(2, 2, 1).SameShape(ImageU8(2, 2, 3)));
}

TEST(Image, BgrPixelsAreOpenCvsLayout) {
  ImageU8 image = MakeBgrImage(5, 4, Bgr8::Gray(9));
  image.SetBgr(3, 2, Bgr8::FromRgb(10, 20, 30));
  EXPECT_EQ(image.At(3, 2, 0), 30);  // blue first
  EXPECT_EQ(image.At(3, 2, 2), 10);
  EXPECT_EQ(image.Bgr(3, 2), Bgr8::FromRgb(10, 20, 30));
  EXPECT_EQ(image.Bgr(0, 0), Bgr8::Gray(9));
  // A cv::Mat header over the data (core/cv_view.h), no copy: row y, column x, B G R.
  cv::Mat mat = CvView(image);
  EXPECT_EQ(mat.type(), CV_8UC3);
  EXPECT_EQ(mat.data, image.data.data());
  EXPECT_EQ(mat.at<cv::Vec3b>(2, 3), cv::Vec3b(30, 20, 10));
  mat.at<cv::Vec3b>(1, 4) = cv::Vec3b(1, 2, 3);
  EXPECT_EQ(image.Bgr(4, 1), Bgr8::FromRgb(3, 2, 1));
}

TEST(Image, ResizeKeepsTheBufferAndFills) {
  ImageU8 image(64, 48, 3, 5);
  const std::uint8_t* buffer = image.data.data();
  image.Resize(32, 24, 1, 200);
  EXPECT_EQ(image.data.data(), buffer);  // smaller: no reallocation
  EXPECT_EQ(image.channels, 1);
  EXPECT_EQ(image.data, std::vector<std::uint8_t>(32 * 24, 200));
  image.Fill(3);
  EXPECT_EQ(image.At(31, 23), 3);
  ImageU8 broken(2, 2, 1);
  broken.data.pop_back();
  EXPECT_FALSE(broken.IsValid());
}

}  // namespace
}  // namespace legtrack
