#include "track/local_statistics.h"


#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace legtrack::internal {
namespace {

// Grows `buffer` only when it is too small (never shrinks: the capacity stays for later calls).
void EnsureSize(std::vector<float>* buffer, std::size_t size) {
  if (buffer->size() < size) buffer->resize(size);
}

// Adds one roi row to its row of cells: per cell the sums of w, w I_c, w I_c^2 (intensities / 255),
// w = weights[x], or 1 without weights; cells of `cell` pixels, `C` channels.
template <int C>
void AccumulateRow(const std::uint8_t* pixels, const float* weights, int width, int cell, float* cells) {
  constexpr int k = 1 + 2 * C;
  constexpr float scale = 1.0f / 255.0f;
  for (int x0 = 0; x0 < width; x0 += cell, cells += k) {
    const int x1 = std::min(x0 + cell, width);
    float sum[k] = {};
    for (int x = x0; x < x1; ++x) {
      const float w = weights ? weights[x] : 1.0f;
      sum[0] += w;
      for (int c = 0; c < C; ++c) {
        const float v = pixels[x * C + c] * scale;
        const float wv = w * v;
        sum[1 + c] += wv;
        sum[1 + C + c] += wv * v;
      }
    }
    for (int q = 0; q < k; ++q) cells[q] += sum[q];
  }
}

}  // namespace

void LocalStatistics::SetImage(const ImageU8& image, const PixelRect& roi, double sigma_px, int cell_px) {
  LEGTRACK_CHECK(!roi.empty() && cell_px >= 1 && (image.channels == 1 || image.channels == 3));
  roi_ = roi;
  channels_ = image.channels;
  cell_ = cell_px;
  image_data_ = image.data.data();
  image_width_ = image.width;
  grid_w_ = (roi.width() + cell_ - 1) / cell_;
  grid_h_ = (roi.height() + cell_ - 1) / cell_;
  // The window is (cell box) * (grid Gaussian) * (bilinear tent); the box and the tent add about
  // (cell^2 - 1) / 4 px^2 of variance, which the grid Gaussian leaves out.
  const double variance = sigma_px * sigma_px - (static_cast<double>(cell_) * cell_ - 1.0) / 4.0;
  grid_sigma_ = std::sqrt(std::max(variance, 0.25)) / cell_;
  const int k = 1 + 2 * channels_;
  const std::size_t cells = static_cast<std::size_t>(grid_w_) * grid_h_;
  EnsureSize(&image_sums_, cells * k);
  EnsureSize(&region_sums_, cells * k);
  EnsureSize(&scratch_, cells * k);
  EnsureSize(&weights_, static_cast<std::size_t>(roi.width()));
  std::fill(image_sums_.begin(), image_sums_.begin() + cells * k, 0.0f);
  for (int y = roi.y0; y < roi.y1; ++y) {
    float* row = image_sums_.data() + static_cast<std::size_t>((y - roi.y0) / cell_) * grid_w_ * k;
    const std::uint8_t* pixels = image.Row(y) + static_cast<std::size_t>(roi.x0) * channels_;
    if (channels_ == 3) {
      AccumulateRow<3>(pixels, nullptr, roi.width(), cell_, row);
    } else {
      AccumulateRow<1>(pixels, nullptr, roi.width(), cell_, row);
    }
  }
  Smooth(&image_sums_, k);
}

void LocalStatistics::SetRegion(const ImageF& phi, double heaviside_epsilon) {
  const int k = 1 + 2 * channels_;
  const std::size_t cells = static_cast<std::size_t>(grid_w_) * grid_h_;
  std::fill(region_sums_.begin(), region_sums_.begin() + cells * k, 0.0f);
  const float inverse_eps = static_cast<float>(1.0 / heaviside_epsilon);
  const std::size_t stride = static_cast<std::size_t>(image_width_) * channels_;
  for (int y = roi_.y0; y < roi_.y1; ++y) {
    const float* phi_row = phi.Row(y) + roi_.x0;
    float* h = weights_.data();
    for (int x = 0; x < roi_.width(); ++x) h[x] = HeavisideFast(phi_row[x], inverse_eps);
    float* row = region_sums_.data() + static_cast<std::size_t>((y - roi_.y0) / cell_) * grid_w_ * k;
    const std::uint8_t* pixels = image_data_ + y * stride + static_cast<std::size_t>(roi_.x0) * channels_;
    if (channels_ == 3) {
      AccumulateRow<3>(pixels, h, roi_.width(), cell_, row);
    } else {
      AccumulateRow<1>(pixels, h, roi_.width(), cell_, row);
    }
  }
  Smooth(&region_sums_, k);
}

// A Gaussian of grid_sigma_ cells over the grid, zero beyond it (the window stops at the roi's edge;
// the means divide by the window's weight there, so nothing outside counts).
void LocalStatistics::Smooth(std::vector<float>* sums, int channels) {
  // Separable, on the preallocated scratch (cv::GaussianBlur allocates its filter engine per call):
  // the normalised kernel of cv::getGaussianKernel, rows into scratch_, then columns back.
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * grid_sigma_)));
  kernel_.resize(2 * radius + 1);  // no allocation after the first call at this size
  double total = 0.0;
  for (int i = -radius; i <= radius; ++i) total += kernel_[i + radius] = std::exp(-0.5 * i * i / (grid_sigma_ * grid_sigma_));
  for (double& k : kernel_) k /= total;
  const int w = grid_w_, h = grid_h_, c = channels;
  float* in = sums->data();
  float* mid = scratch_.data();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int ch = 0; ch < c; ++ch) {
        double acc = 0.0;
        for (int i = std::max(-radius, -x); i <= std::min(radius, w - 1 - x); ++i) {
          acc += kernel_[i + radius] * in[(static_cast<std::size_t>(y) * w + x + i) * c + ch];
        }
        mid[(static_cast<std::size_t>(y) * w + x) * c + ch] = static_cast<float>(acc);
      }
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int ch = 0; ch < c; ++ch) {
        double acc = 0.0;
        for (int i = std::max(-radius, -y); i <= std::min(radius, h - 1 - y); ++i) {
          acc += kernel_[i + radius] * mid[(static_cast<std::size_t>(y + i) * w + x) * c + ch];
        }
        in[(static_cast<std::size_t>(y) * w + x) * c + ch] = static_cast<float>(acc);
      }
    }
  }
}

void LocalStatistics::At(int x, int y, RegionMoments* m) const {
  const int k = 1 + 2 * channels_;
  const float u = std::clamp((x - roi_.x0 + 0.5f) / cell_ - 0.5f, 0.0f, static_cast<float>(grid_w_ - 1));
  const float v = std::clamp((y - roi_.y0 + 0.5f) / cell_ - 0.5f, 0.0f, static_cast<float>(grid_h_ - 1));
  const int i0 = static_cast<int>(u), j0 = static_cast<int>(v);
  const int i1 = std::min(i0 + 1, grid_w_ - 1), j1 = std::min(j0 + 1, grid_h_ - 1);
  const float a = u - i0, b = v - j0;
  const float w00 = (1 - a) * (1 - b), w10 = a * (1 - b), w01 = (1 - a) * b, w11 = a * b;
  const std::size_t o00 = (static_cast<std::size_t>(j0) * grid_w_ + i0) * k;
  const std::size_t o10 = (static_cast<std::size_t>(j0) * grid_w_ + i1) * k;
  const std::size_t o01 = (static_cast<std::size_t>(j1) * grid_w_ + i0) * k;
  const std::size_t o11 = (static_cast<std::size_t>(j1) * grid_w_ + i1) * k;
  float image[7], region[7];
  for (int q = 0; q < k; ++q) {
    image[q] = w00 * image_sums_[o00 + q] + w10 * image_sums_[o10 + q] + w01 * image_sums_[o01 + q] +
               w11 * image_sums_[o11 + q];
    region[q] = w00 * region_sums_[o00 + q] + w10 * region_sums_[o10 + q] + w01 * region_sums_[o01 + q] +
                w11 * region_sums_[o11 + q];
  }
  const float w1 = region[0], w2 = image[0] - region[0];
  m->weight_object = w1;
  m->weight_background = w2;
  const float inv1 = w1 > 0.0f ? 1.0f / w1 : 0.0f, inv2 = w2 > 0.0f ? 1.0f / w2 : 0.0f;
  for (int c = 0; c < channels_; ++c) {
    const float m1 = region[1 + c] * inv1, m2 = (image[1 + c] - region[1 + c]) * inv2;
    m->mean_object[c] = m1;
    m->mean_background[c] = m2;
    m->var_object[c] = region[1 + channels_ + c] * inv1 - m1 * m1;
    m->var_background[c] = (image[1 + channels_ + c] - region[1 + channels_ + c]) * inv2 - m2 * m2;
  }
}

std::vector<const void*> LocalStatistics::BufferAddresses() const {
  return {image_sums_.data(), region_sums_.data(), scratch_.data(), weights_.data()};
}

}  // namespace legtrack::internal
