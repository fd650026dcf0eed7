// The one bridge from Image<T> (core/image.h) to OpenCV, for .cc files only: OpenCV stays out of the
// project's headers, so never include this from a header. Header-only; a target that includes it
// links opencv_core itself.
//
//   cv::Mat mat = CvView(image);          // no copy: writes through `mat` change `image`
//   cv::GaussianBlur(CvView(in), ...);    // a const image: OpenCV only reads it
//
// The Mat is valid while the image lives and is not resized.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <type_traits>

#include "core/image.h"

namespace legtrack {

// The OpenCV type of `channels` values of type T (uint8_t, uint16_t, int32_t, float).
template <typename T>
int CvTypeOf(int channels) {
  if constexpr (std::is_same_v<T, std::uint8_t>) {
    return CV_8UC(channels);
  } else if constexpr (std::is_same_v<T, std::uint16_t>) {
    return CV_16UC(channels);
  } else if constexpr (std::is_same_v<T, std::int32_t>) {
    return CV_32SC(channels);
  } else {
    static_assert(std::is_same_v<T, float>, "Image<T> has no OpenCV type");
    return CV_32FC(channels);
  }
}

// A cv::Mat header over the image's pixels.
template <typename T>
cv::Mat CvView(Image<T>& image) {
  return cv::Mat(image.height, image.width, CvTypeOf<T>(image.channels), image.data.data());
}

// The same over a const image, for OpenCV functions that only read (cv::Mat has no const view:
// writing through this one is a bug).
template <typename T>
cv::Mat CvView(const Image<T>& image) {
  return cv::Mat(image.height, image.width, CvTypeOf<T>(image.channels), const_cast<T*>(image.data.data()));
}

}  // namespace legtrack
