// The per-pixel rays of a camera: the exact undistortion (core/camera.h) of every pixel centre and of
// an N x N grid of sub-pixel positions per pixel, computed once per camera. Used by the textured-scene
// renderer (render/textured_scene.h) for its sub-samples; any stage that casts rays through every
// pixel (the tracker) takes them from here.
//
// Pixels: OpenCV's convention (core/camera.h). Sub-sample s = j N + i of pixel (x, y) is at the image
// point (x - 0.5 + (i + 0.5) / N, y - 0.5 + (j + 0.5) / N): the centre of the sub-cell of side 1/N it
// owns.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/camera.h"

namespace legtrack {

// N, the sub-samples per pixel along each axis, of the ray table and the textured renderer.
inline constexpr int kDefaultSamplesPerAxis = 4;

// The per-camera cache of sub-sample rays: the undistortion of every sub-sample position of an
// image, the expensive part of ray casting (a Newton solve per ray). Depends on the intrinsics (image
// size, fx, fy, cx, cy, distortion) and N only, not on cam_from_world or the scene: build it once per
// camera and cast any number of scenes and poses with it. Immutable after construction, so one
// table may serve many threads.
//
// Storage per pixel: the undistorted normalised point of the pixel centre (2 doubles), the 2x2
// Jacobian d(x, y)/d(u, v) there (4 floats; used for the footprints only) and each sub-sample's
// offset from the centre's point (2 N^2 floats; the offsets are < 1 px / f, so float keeps them to
// ~1e-11 normalised units, ~1e-8 px). 160 bytes per pixel at N = 4: 49 MB at 640x480, 210 MB at
// 1280x1024. A sub-sample whose undistortion does not converge (beyond the lens model's fold) has
// no ray; a renderer leaves it out of its pixel's mean.
class CameraRayTable {
 public:
  // Throws InputError when camera.Validate() fails or samples_per_axis is outside [1, 16].
  // cam_from_world and name are ignored (kept for the error messages only). Rows are computed on
  // num_threads threads (>= 1); the table does not depend on the thread count.
  explicit CameraRayTable(const Camera& camera, int samples_per_axis = kDefaultSamplesPerAxis,
                          int num_threads = 1);

  int width() const { return camera_.width; }
  int height() const { return camera_.height; }
  int samples_per_axis() const { return n_; }
  int samples_per_pixel() const { return n_ * n_; }
  // The camera the table was built for (its cam_from_world as given).
  const Camera& camera() const { return camera_; }
  // Whether `camera` has exactly the intrinsics and image size this table was built with.
  bool Matches(const Camera& camera) const;

  // Sub-sample s (row-major in the N x N grid: s = j N + i) of pixel (x, y): its image position and
  // the undistorted normalised point (x_n, y_n), the camera-frame ray (x_n, y_n, 1). NaN when the
  // undistortion failed.
  Eigen::Vector2d SamplePixel(int x, int y, int s) const;
  Eigen::Vector2d SampleNormalized(int x, int y, int s) const;

  // The arrays of pixel p = y * width + x, for inner loops: the centre's undistorted normalised point
  // (2 doubles; NaN when its undistortion failed), d(x_n, y_n)/d(u, v) there (4 floats, row-major;
  // zero when it failed) and the sub-samples' offsets from the centre's point (2 N^2 floats, sample
  // s at 2 s; NaN for failed sub-samples).
  const double* CentreOf(size_t pixel) const { return centres_.data() + 2 * pixel; }
  const float* JacobianOf(size_t pixel) const { return jacobians_.data() + 4 * pixel; }
  const float* OffsetsOf(size_t pixel) const { return offsets_.data() + static_cast<size_t>(2 * n_ * n_) * pixel; }

  int64_t num_invalid_samples() const { return num_invalid_; }
  // Largest normalised radius |(x_n, y_n)| over the valid sub-samples (the field of view's edge).
  double max_normalized_radius() const { return max_radius_; }
  size_t MemoryBytes() const;

 private:
  // Fills the rays of row y; adds its failed sub-samples to *num_invalid and raises *max_radius.
  void FillRow(int y, int64_t* num_invalid, double* max_radius);

  Camera camera_;
  int n_ = kDefaultSamplesPerAxis;
  int64_t num_invalid_ = 0;
  double max_radius_ = 0.0;
  std::vector<double> centres_;   // 2 per pixel; NaN when the centre's undistortion failed
  std::vector<float> jacobians_;  // 4 per pixel, row-major d(x_n, y_n)/d(u, v)
  std::vector<float> offsets_;    // 2 N^2 per pixel; NaN for failed sub-samples
};

}  // namespace legtrack
