#include "core/camera_rays.h"

#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/parallel.h"

namespace legtrack {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

// The undistortion of `pixel` started at `start`, a nearby solution moved by the local Jacobian:
// the same Newton iteration and stopping rule as a start at the distorted point, in fewer
// iterations (1-2 instead of 3-6). Where such a start fails (or there is none: NaN), the usual start
// is tried too, so no ray is lost to it.
UndistortResult UndistortFrom(const Camera& camera, const Eigen::Vector2d& pixel, const Eigen::Vector2d& start) {
  const Eigen::Vector2d distorted = camera.PixelToDistortedNormalized(pixel);
  if (start.allFinite()) {
    const UndistortResult warm = Undistort(camera.distortion, distorted, start);
    if (warm.IsUsable()) return warm;
  }
  return Undistort(camera.distortion, distorted);
}

}  // namespace

CameraRayTable::CameraRayTable(const Camera& camera, int samples_per_axis, int num_threads)
    : camera_(camera), n_(samples_per_axis) {
  const std::string problem = camera.Validate();
  if (!problem.empty()) ThrowInputError("camera '" + camera.name + "'", problem);
  if (samples_per_axis < 1 || samples_per_axis > 16) {
    ThrowInputError("ray table of camera '" + camera.name + "'",
                    "samples_per_axis = " + std::to_string(samples_per_axis) + ": must be in [1, 16]");
  }
  if (num_threads < 1) ThrowInputError("ray table", "num_threads must be >= 1");
  const int h = camera.height;
  const size_t pixels = static_cast<size_t>(camera.width) * h;
  centres_.resize(2 * pixels);
  jacobians_.resize(4 * pixels);
  offsets_.resize(2 * static_cast<size_t>(n_ * n_) * pixels);
  std::vector<int64_t> row_invalid(h, 0);
  std::vector<double> row_radius(h, 0.0);
  ParallelFor(
      0, h, [&](int64_t y) { FillRow(static_cast<int>(y), &row_invalid[y], &row_radius[y]); },
      {.num_threads = std::max(1, std::min(num_threads, h))});
  for (int y = 0; y < h; ++y) {
    num_invalid_ += row_invalid[y];
    max_radius_ = std::max(max_radius_, row_radius[y]);
  }
}

void CameraRayTable::FillRow(int y, int64_t* num_invalid, double* max_radius) {
  const int samples = n_ * n_;
  // Each pixel centre starts from its left neighbour's solution, the sub-samples from their centre's.
  Eigen::Vector2d next_centre_start(kNaN, kNaN);  // none at the row start
  for (int x = 0; x < camera_.width; ++x) {
    const size_t pixel = static_cast<size_t>(y) * camera_.width + x;
    double* centre = centres_.data() + 2 * pixel;
    float* jac = jacobians_.data() + 4 * pixel;
    float* off = offsets_.data() + 2 * samples * pixel;
    const UndistortResult c = UndistortFrom(camera_, Eigen::Vector2d(x, y), next_centre_start);
    if (!c.IsUsable()) {
      centre[0] = centre[1] = kNaN;
      std::fill(jac, jac + 4, 0.0f);
      std::fill(off, off + 2 * samples, kNaNf);
      *num_invalid += samples;
      next_centre_start = Eigen::Vector2d(kNaN, kNaN);
      continue;
    }
    centre[0] = c.normalized.x();
    centre[1] = c.normalized.y();
    // d(x_n, y_n)/d(u, v) = (d Distort / d x_n)^-1 diag(1 / fx, 1 / fy).
    Eigen::Matrix2d J_distorted_normalized;
    Distort(camera_.distortion, c.normalized, &J_distorted_normalized);
    const Eigen::Matrix2d J =
        J_distorted_normalized.inverse() * Eigen::Vector2d(1.0 / camera_.fx, 1.0 / camera_.fy).asDiagonal();
    jac[0] = static_cast<float>(J(0, 0));
    jac[1] = static_cast<float>(J(0, 1));
    jac[2] = static_cast<float>(J(1, 0));
    jac[3] = static_cast<float>(J(1, 1));
    next_centre_start = c.normalized + J.col(0);
    for (int s = 0; s < samples; ++s) {
      const Eigen::Vector2d p = SamplePixel(x, y, s);
      const UndistortResult u = UndistortFrom(camera_, p, c.normalized + J * (p - Eigen::Vector2d(x, y)));
      if (!u.IsUsable()) {
        off[2 * s] = off[2 * s + 1] = kNaNf;
        ++*num_invalid;
        continue;
      }
      off[2 * s] = static_cast<float>(u.normalized.x() - c.normalized.x());
      off[2 * s + 1] = static_cast<float>(u.normalized.y() - c.normalized.y());
      *max_radius = std::max(*max_radius, u.normalized.norm());
    }
  }
}

bool CameraRayTable::Matches(const Camera& camera) const {
  return camera.width == camera_.width && camera.height == camera_.height && camera.fx == camera_.fx &&
         camera.fy == camera_.fy && camera.cx == camera_.cx && camera.cy == camera_.cy &&
         camera.distortion.ToVector() == camera_.distortion.ToVector();
}

Eigen::Vector2d CameraRayTable::SamplePixel(int x, int y, int s) const {
  return Eigen::Vector2d(x - 0.5 + (s % n_ + 0.5) / n_, y - 0.5 + (s / n_ + 0.5) / n_);
}

Eigen::Vector2d CameraRayTable::SampleNormalized(int x, int y, int s) const {
  const size_t pixel = static_cast<size_t>(y) * width() + x;
  const double* c = centres_.data() + 2 * pixel;
  const float* o = offsets_.data() + 2 * n_ * n_ * pixel;
  return Eigen::Vector2d(c[0] + o[2 * s], c[1] + o[2 * s + 1]);
}

size_t CameraRayTable::MemoryBytes() const {
  return centres_.size() * sizeof(double) + (jacobians_.size() + offsets_.size()) * sizeof(float);
}

}  // namespace legtrack
