// Two-region colour scores of the first-pose search (track/first_pose.h): how much a region of an
// image differs from the pixels around it, with nothing known about either but the image. Each
// region is summarised by its colour histogram (3 levels per channel of a BGR image: 27 bins; 8 of a
// gray one), and two regions by the Bhattacharyya distance of their normalised histograms,
//   d = 1 - sum_b sqrt(p_b q_b)  in [0, 1]:
// 0 when the two look alike (a region on the background, or where nothing of the person is), near 1
// when they share no colour. Histograms, not means and variances: a person's legs are several
// colours at once (skin and black shorts, a suit and the floor between the feet), and a mean of them
// can match the surroundings' mean. The method and why: docs/METHODS.md#track-the-first-pose-trackfirst_poseh-trackregion_scoreh.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/image.h"
#include "track/pixel_rect.h"

namespace legtrack::internal {

inline constexpr int kMaxHistogramBins = 27;

// The pixel counts of a region per colour bin.
struct RegionHistogram {
  double count = 0.0;
  std::array<double, kMaxHistogramBins> bins{};
  void Add(const RegionHistogram& other);
};

// The bin of a pixel's channel values (`channels` 1 or 3).
inline int ColourBin(const std::uint8_t* pixel, int channels) {
  if (channels == 1) return pixel[0] >> 5;  // 8 levels
  auto level = [](std::uint8_t v) { return v < 85 ? 0 : v < 170 ? 1 : 2; };
  return level(pixel[0]) * 9 + level(pixel[1]) * 3 + level(pixel[2]);
}
inline int NumColourBins(int channels) { return channels == 1 ? 8 : 27; }

// The Bhattacharyya distance of two regions' histograms (file comment); 0 when either has fewer than
// `min_pixels` pixels.
double RegionContrast(const RegionHistogram& a, const RegionHistogram& b, double min_pixels = 16.0);

// Summed-area tables of the colour bins of an image, at 1 / scale of its size (scale: the smallest
// whole number that brings its height to 480 rows or fewer), so any axis-aligned rectangle's
// histogram costs one lookup per bin and corner. Keeps its buffers between images of one size.
class IntegralHistogram {
 public:
  void Set(const ImageU8& image);
  int scale() const { return scale_; }
  // The histogram over `rect` (full-size pixels, rounded to the table's cells, clipped to the image),
  // counted in table cells.
  RegionHistogram Histogram(PixelRect rect) const;

 private:
  int width_ = 0, height_ = 0, bins_ = 27, scale_ = 1;
  std::vector<std::uint32_t> table_;  // (width + 1) x (height + 1) x bins
};

// The histograms of `image` inside (mask != 0) and outside (mask == 0) the mask over `roi`.
void MaskRegionHistograms(const ImageU8& image, const ImageU8& mask, const PixelRect& roi, RegionHistogram* inside,
                          RegionHistogram* outside);

}  // namespace legtrack::internal
