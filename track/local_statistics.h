// The local Gaussian densities of the segmentation (track/segmentation.h): per pixel the weighted
// means and variances, per channel, of the object region (weights H(Phi)) and of the background
// (weights 1 - H(Phi)) in a Gaussian window that stops at the roi's edge. Internal to the track
// library; the method and its window: docs/METHODS.md#track-segmentation-tracksegmentationh.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/image.h"
#include "track/segmentation.h"

namespace legtrack::internal {

// The smoothed Heaviside H(s) = 1/2 (1 + 2/pi atan(s / eps)) and H'(s) = eps / (pi (eps^2 + s^2)).
// HeavisideFast: the same within 1e-6 in float (a polynomial arctangent that vectorises).
inline double Heaviside(double s, double eps) { return 0.5 + std::atan(s / eps) / M_PI; }
inline float HeavisideDerivative(float s, float eps) {
  return eps / (static_cast<float>(M_PI) * (eps * eps + s * s));
}
inline float HeavisideFast(float s, float inverse_eps) {
  const float x = s * inverse_eps;
  const float ax = std::fabs(x);
  const bool big = ax > 1.0f;
  const float z = big ? 1.0f / ax : ax;
  const float z2 = z * z;
  // atan on [0, 1]: Abramowitz and Stegun 4.4.49 (|error| <= 2e-8 rad, float rounding aside).
  float p = 0.0028662257f;
  p = p * z2 - 0.0161657367f;
  p = p * z2 + 0.0429096138f;
  p = p * z2 - 0.0752896400f;
  p = p * z2 + 0.1065626393f;
  p = p * z2 - 0.1420889944f;
  p = p * z2 + 0.1999355085f;
  p = p * z2 - 0.3333314528f;
  float a = (p * z2 + 1.0f) * z;
  a = big ? 1.5707963268f - a : a;
  a = x < 0.0f ? -a : a;
  return 0.5f + a * static_cast<float>(1.0 / M_PI);
}

// Means and variances of the two regions at one pixel, `channels` values each (intensity / 255).
// weight_object / weight_background: the window's total weight of each region (relative units).
struct RegionMoments {
  float mean_object[3], var_object[3], mean_background[3], var_background[3];
  float weight_object = 0.0f, weight_background = 0.0f;
};

class LocalStatistics {
 public:
  // The image's window sums over the roi (once per image and roi): sigma_px the window's standard
  // deviation, cell_px the grid's cell side (docs/METHODS.md).
  void SetImage(const ImageU8& image, const PixelRect& roi, double sigma_px, int cell_px);
  // The region sums for weights H(phi) over the roi given to SetImage.
  void SetRegion(const ImageF& phi, double heaviside_epsilon);
  // Moments at pixel (x, y) of the roi (unfloored variances).
  void At(int x, int y, RegionMoments* moments) const;
  int channels() const { return channels_; }
  std::vector<const void*> BufferAddresses() const;

 private:
  void Smooth(std::vector<float>* sums, int channels);
  PixelRect roi_;
  int channels_ = 1;
  int cell_ = 1;
  int grid_w_ = 0, grid_h_ = 0;
  double grid_sigma_ = 1.0;
  const std::uint8_t* image_data_ = nullptr;  // the image of SetImage (read by At)
  int image_width_ = 0;
  std::vector<float> image_sums_;   // grid, 1 + 2C interleaved: count, I_c, I_c^2
  std::vector<float> region_sums_;  // grid, 1 + 2C interleaved: H, H I_c, H I_c^2
  std::vector<float> scratch_;      // smoothing output
  std::vector<double> kernel_;      // the smoothing's Gaussian taps
  std::vector<float> weights_;      // roi row of H values
};

}  // namespace legtrack::internal
