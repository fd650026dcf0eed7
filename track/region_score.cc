#include "track/region_score.h"

#include <algorithm>

namespace legtrack::internal {

void RegionSums::Add(const RegionSums& other) {
  count += other.count;
  for (int c = 0; c < 3; ++c) sum[c] += other.sum[c], squares[c] += other.squares[c];
}

double RegionContrast(const RegionSums& inside, const RegionSums& outside, int channels, double floor,
                      double min_pixels) {
  if (inside.count < min_pixels || outside.count < min_pixels) return 0.0;
  double s = 0.0;
  for (int c = 0; c < channels; ++c) {
    const double mi = inside.sum[c] / inside.count, mo = outside.sum[c] / outside.count;
    const double vi = std::max(0.0, inside.squares[c] / inside.count - mi * mi);
    const double vo = std::max(0.0, outside.squares[c] / outside.count - mo * mo);
    s += (mi - mo) * (mi - mo) / (vi + vo + floor * floor);
  }
  return s / (1.0 + s);
}

void IntegralImage::Set(const ImageU8& image) {
  width_ = image.width, height_ = image.height, channels_ = image.channels;
  const int stride = 2 * channels_;
  const size_t row = static_cast<size_t>(width_ + 1) * stride;
  table_.assign(row * (height_ + 1), 0.0);
  constexpr double kScale = 1.0 / 255.0;
  double running[6];
  for (int y = 0; y < height_; ++y) {
    std::fill(running, running + stride, 0.0);
    const std::uint8_t* pixels = image.Pixel(0, y);
    const double* above = &table_[static_cast<size_t>(y) * row];
    double* out = &table_[static_cast<size_t>(y + 1) * row];
    for (int x = 0; x < width_; ++x) {
      for (int c = 0; c < channels_; ++c) {
        const double v = pixels[x * channels_ + c] * kScale;
        running[2 * c] += v;
        running[2 * c + 1] += v * v;
      }
      const size_t o = static_cast<size_t>(x + 1) * stride;
      for (int k = 0; k < stride; ++k) out[o + k] = above[o + k] + running[k];
    }
  }
}

RegionSums IntegralImage::Sums(PixelRect r) const {
  RegionSums s;
  r.x0 = std::clamp(r.x0, 0, width_), r.x1 = std::clamp(r.x1, 0, width_);
  r.y0 = std::clamp(r.y0, 0, height_), r.y1 = std::clamp(r.y1, 0, height_);
  if (r.empty()) return s;
  const int stride = 2 * channels_;
  const size_t row = static_cast<size_t>(width_ + 1) * stride;
  auto at = [&](int x, int y, int k) { return table_[static_cast<size_t>(y) * row + static_cast<size_t>(x) * stride + k]; };
  auto box = [&](int k) { return at(r.x1, r.y1, k) - at(r.x0, r.y1, k) - at(r.x1, r.y0, k) + at(r.x0, r.y0, k); };
  s.count = static_cast<double>(r.area());
  for (int c = 0; c < channels_; ++c) {
    s.sum[c] = box(2 * c);
    s.squares[c] = box(2 * c + 1);
  }
  return s;
}

void MaskRegionSums(const ImageU8& image, const ImageU8& mask, const PixelRect& roi, RegionSums* inside,
                    RegionSums* outside) {
  *inside = RegionSums{};
  *outside = RegionSums{};
  constexpr double kScale = 1.0 / 255.0;
  const int channels = image.channels;
  for (int y = roi.y0; y < roi.y1; ++y) {
    const std::uint8_t* pixels = image.Pixel(0, y);
    const std::uint8_t* m = mask.Pixel(0, y);
    for (int x = roi.x0; x < roi.x1; ++x) {
      RegionSums* s = m[x] != 0 ? inside : outside;
      s->count += 1.0;
      for (int c = 0; c < channels; ++c) {
        const double v = pixels[x * channels + c] * kScale;
        s->sum[c] += v;
        s->squares[c] += v * v;
      }
    }
  }
}

}  // namespace legtrack::internal
