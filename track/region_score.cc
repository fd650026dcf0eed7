#include "track/region_score.h"

#include <algorithm>
#include <cmath>

namespace legtrack::internal {

void RegionHistogram::Add(const RegionHistogram& other) {
  count += other.count;
  for (int b = 0; b < kMaxHistogramBins; ++b) bins[b] += other.bins[b];
}

double RegionContrast(const RegionHistogram& a, const RegionHistogram& b, double min_pixels) {
  if (a.count < min_pixels || b.count < min_pixels) return 0.0;
  double coefficient = 0.0;
  for (int k = 0; k < kMaxHistogramBins; ++k) coefficient += std::sqrt(a.bins[k] * b.bins[k]);
  return std::clamp(1.0 - coefficient / std::sqrt(a.count * b.count), 0.0, 1.0);
}

void IntegralHistogram::Set(const ImageU8& image) {
  scale_ = std::max(1, (image.height + 479) / 480);
  width_ = image.width / scale_, height_ = image.height / scale_;
  bins_ = NumColourBins(image.channels);
  const size_t row = static_cast<size_t>(width_ + 1) * bins_;
  table_.assign(row * (height_ + 1), 0u);
  std::vector<std::uint32_t> running(bins_);
  for (int y = 0; y < height_; ++y) {
    std::fill(running.begin(), running.end(), 0u);
    const std::uint32_t* above = &table_[static_cast<size_t>(y) * row];
    std::uint32_t* out = &table_[static_cast<size_t>(y + 1) * row];
    // The cell's centre pixel stands for the cell.
    const std::uint8_t* pixels = image.Pixel(0, y * scale_ + scale_ / 2);
    for (int x = 0; x < width_; ++x) {
      ++running[ColourBin(pixels + static_cast<size_t>(x * scale_ + scale_ / 2) * image.channels, image.channels)];
      const size_t o = static_cast<size_t>(x + 1) * bins_;
      for (int k = 0; k < bins_; ++k) out[o + k] = above[o + k] + running[k];
    }
  }
}

RegionHistogram IntegralHistogram::Histogram(PixelRect r) const {
  RegionHistogram h;
  auto cell = [&](int v, int n) { return std::clamp(static_cast<int>(std::lround(double(v) / scale_)), 0, n); };
  r = {cell(r.x0, width_), cell(r.y0, height_), cell(r.x1, width_), cell(r.y1, height_)};
  if (r.empty()) return h;
  const size_t row = static_cast<size_t>(width_ + 1) * bins_;
  auto at = [&](int x, int y, int k) {
    return static_cast<double>(table_[static_cast<size_t>(y) * row + static_cast<size_t>(x) * bins_ + k]);
  };
  h.count = static_cast<double>(r.area());
  for (int k = 0; k < bins_; ++k) h.bins[k] = at(r.x1, r.y1, k) - at(r.x0, r.y1, k) - at(r.x1, r.y0, k) + at(r.x0, r.y0, k);
  return h;
}

void MaskRegionHistograms(const ImageU8& image, const ImageU8& mask, const PixelRect& roi, RegionHistogram* inside,
                          RegionHistogram* outside) {
  *inside = RegionHistogram{};
  *outside = RegionHistogram{};
  const int channels = image.channels;
  for (int y = roi.y0; y < roi.y1; ++y) {
    const std::uint8_t* pixels = image.Pixel(0, y);
    const std::uint8_t* m = mask.Pixel(0, y);
    for (int x = roi.x0; x < roi.x1; ++x) {
      RegionHistogram* h = m[x] != 0 ? inside : outside;
      h->count += 1.0;
      h->bins[ColourBin(pixels + static_cast<size_t>(x) * channels, channels)] += 1.0;
    }
  }
}

}  // namespace legtrack::internal
