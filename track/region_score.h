// Two-region colour scores of the first-pose search (track/first_pose.h): how well a region of an
// image stands out from the pixels around it, with nothing known about either but the image. Each
// region is summarised by its mean and variance per channel (intensity / 255), and the two by
//   s = sum over channels of (mean_in - mean_out)^2 / (var_in + var_out + floor^2),
// a Fisher discriminant, reported bounded as s / (1 + s) in [0, 1): 0 when the two regions look
// alike (a region on the background, or where nothing of the person is), near 1 for the person's
// suit against the lab. The method and why this score: docs/METHODS.md, "track: the first pose".
#pragma once

#include <vector>

#include "core/image.h"
#include "track/pixel_rect.h"

namespace legtrack::internal {

// Sums of the pixels of a region: count, and per channel sum and sum of squares (intensity / 255).
struct RegionSums {
  double count = 0.0;
  double sum[3] = {0.0, 0.0, 0.0};
  double squares[3] = {0.0, 0.0, 0.0};
  void Add(const RegionSums& other);
};

// The bounded Fisher score of two regions (file comment) over `channels` channels; 0 when either
// region has fewer than `min_pixels` pixels. `floor` is the standard deviation floor (intensity / 255).
double RegionContrast(const RegionSums& inside, const RegionSums& outside, int channels, double floor = 2.0 / 255.0,
                      double min_pixels = 16.0);

// Summed-area tables of an image (per channel, of the values and their squares): the sums of any
// axis-aligned rectangle in constant time. Keeps its buffers between images of one size.
class IntegralImage {
 public:
  void Set(const ImageU8& image);
  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  // The sums over `rect` clipped to the image (an empty rectangle gives zeros).
  RegionSums Sums(PixelRect rect) const;

 private:
  int width_ = 0, height_ = 0, channels_ = 1;
  std::vector<double> table_;  // (width + 1) x (height + 1) x 2 channels
};

// The sums of `image` inside (mask != 0) and outside (mask == 0) the mask, over the pixels of `roi`.
void MaskRegionSums(const ImageU8& image, const ImageU8& mask, const PixelRect& roi, RegionSums* inside,
                    RegionSums* outside);

}  // namespace legtrack::internal
