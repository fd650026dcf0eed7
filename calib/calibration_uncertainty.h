// How far a calibrated camera's projection can be trusted across its image: the covariance of its
// intrinsics (fx fy cx cy k1 k2 p1 p2 k3, from the bundle adjustment's ceres::Covariance, scaled by
// the residual variance; calib/calibration.h) propagated to a standard deviation of the projected
// pixel, per pixel of a grid over the whole image (calib/calibration.cc calls this after the solve).
//
// The figure per pixel p: sigma_px = sqrt(trace(J Sigma_theta J^T)), J the 2x9 Jacobian of p's
// pixel with respect to the intrinsics at a fixed ray (first order), the RMS length of the pixel
// error the intrinsics' uncertainty alone makes at p; the camera's pose is left out. Largest towards
// the borders, and where no corner was seen.
// Method: docs/METHODS.md#calib-the-pixel-uncertainty-of-the-intrinsics-calibcalibration_uncertaintyh
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "core/camera.h"

namespace legtrack {

using Matrix9d = Eigen::Matrix<double, 9, 9>;

struct PixelUncertaintyOptions {
  // The grid over the whole image at which sigma_px is evaluated: grid_cols x grid_rows pixels,
  // evenly spaced from pixel 0 to width - 1 (height - 1), so the four image corners are grid points.
  // >= 2 each. Default 33 x 25: every 20 px at 640x480, every 40 px at 1280x1024; sigma_px is a
  // smooth low-order function of the pixel whose maximum lay on the image border (at a corner, or
  // mid-edge for the 4-view ChArUco set) in every calibration measured, and the border's pixels
  // are sampled every grid spacing, the corners exactly.
  int grid_cols = 33;
  int grid_rows = 25;
  // Warning (CalibrationResult::warnings): a camera whose sigma_px over the whole image exceeds
  // max_extrapolation_ratio x its largest sigma_px over the observed region, and exceeds it by more
  // than min_extrapolation_px, has parts of its image where the calibration is an extrapolation: the
  // target was not seen there. The threshold is relative to the observed region's figure because
  // sigma_px has a floor set by the focal length's and principal point's uncertainty (and scales
  // with the focal length in pixels) that says nothing about coverage: measured at the principal
  // point, 0.28-0.36 px on the demo session's well-covered cameras and 0.59-0.61 px on OpenCV's real
  // chessboard stereo set, so no single pixel figure separates the cases. It fires whatever the
  // coverage fraction (CalibrationOptions::min_coverage_warning). Measured ratios max_image_px /
  // max_observed_px (`make demo`'s calibration step; tests/calib/calibration_test.cc and
  // point_target_real_test.cc print theirs):
  // - demo session, cube carried through the volume (its corners reach the image borders, coverage
  //   62-76 %): 1.06-1.10; the synthetic 1280x1024 ring rig likewise (75-79 %): 1.03-1.06;
  // - the same demo session with the cube in the middle of the volume (coverage 30-34 %; its
  //   distortion then differs from the truth by up to 4.4 px at the image corners): 2.0-2.8; the
  //   ring rig likewise (35-36 %): 1.9-2.6; the cube kept in the image centre (10-11 %): 11-18;
  // - OpenCV's real chessboard stereo set (coverage 46 %): 4.1 (left) and 1.4 (right) camera, 21
  //   and 5.3 with k3 estimated; the real ChArUco set (4 views, 21 %) with k3: 5.4 (without k3 its
  //   calibration is uncertain everywhere, 1.08; the views and coverage warnings fire).
  // > 1; default 1.5: between 1.10 and 1.9.
  double max_extrapolation_ratio = 1.5;
  // The absolute part of the rule above, pixels (>= 0), so that tiny figures (a few hundredths of a
  // pixel) do not warn. Default 0.25 px: about the corner noise of sharp detections (0.1-0.2 px);
  // the demo's well-covered cameras differ by 0.02-0.04 px, its middle-of-the-volume ones by
  // 0.67-1.29 px.
  double min_extrapolation_px = 0.25;
  // No warning at all (the figures are still computed and reported).
  bool warn = true;

  // InputError naming the field and the rule.
  void Validate() const;
};

// One camera's sigma_px (file comment) over the whole image and over the region it saw the target in.
struct CameraPixelUncertainty {
  std::string camera;
  bool valid = false;  // false: see why_not_valid; the figures are 0
  // Why not valid, for messages: "no covariance" (not computed, rank-deficient), or that the distortion
  // cannot be inverted at any pixel of the grid (no ray to propagate the covariance along).
  std::string why_not_valid = "no covariance";
  int width = 0, height = 0;
  // Over the whole image: the largest sigma_px on the grid, the grid pixel where it is and the
  // image region that pixel is in (ImageRegionName: "top-left corner", "left edge", "centre", ...).
  double max_image_px = 0;
  Eigen::Vector2d max_image_at = Eigen::Vector2d::Zero();
  std::string max_image_where;
  // Over the observed region, the convex hull of the camera's detected corners (all of them, as
  // ConvexHullCoverage counts them): the largest sigma_px at the hull's vertices, along its edges (every
  // grid spacing) and at the grid pixels inside it. Only with >= 3 detections (has_observed).
  bool has_observed = false;
  double observed_hull_fraction = 0;  // hull area / image area
  double max_observed_px = 0;
  Eigen::Vector2d max_observed_at = Eigen::Vector2d::Zero();
  std::string max_observed_where;
  // At the principal point (the focal length's and principal point's part alone).
  double principal_point_px = 0;
  // The grid, row-major (grid_px[row * grid_cols + col] at GridPixel(col, row)); NaN where the
  // distortion could not be inverted (beyond its fold). For the picture (calib/calibration_io.h).
  int grid_cols = 0, grid_rows = 0;
  std::vector<double> grid_px;

  Eigen::Vector2d GridPixel(int col, int row) const;
  // One line: the figures and where.
  std::string BriefReport() const;
};

// sigma_px at `pixel` of `camera` (file comment) and, optional, the 2x2 pixel covariance. False when
// the pixel's ray cannot be found (the undistortion does not converge there).
bool PixelSigma(const Camera& camera, const Matrix9d& intrinsics_covariance, const Eigen::Vector2d& pixel,
                double* sigma_px, Eigen::Matrix2d* pixel_covariance = nullptr);

// The figures of CameraPixelUncertainty for one camera, its intrinsics' covariance (9x9, order of
// Camera::IntrinsicsVector, zero rows for fixed parameters) and the pixels of its detections.
CameraPixelUncertainty ComputePixelUncertainty(const Camera& camera, const Matrix9d& intrinsics_covariance,
                                               const std::vector<Eigen::Vector2d>& observed_pixels,
                                               const PixelUncertaintyOptions& options = {});

// The warning for a camera whose whole-image figure exceeds its observed region's by the rule of
// PixelUncertaintyOptions (naming the camera, the figures, where and what to do), or empty.
// The whole-image figure above which a camera warns: max(max_extrapolation_ratio x max_observed_px,
// max_observed_px + min_extrapolation_px); infinity without an observed region.
double PixelUncertaintyWarningLevel(const CameraPixelUncertainty& u, const PixelUncertaintyOptions& options);
std::string PixelUncertaintyWarning(const CameraPixelUncertainty& u, const PixelUncertaintyOptions& options);

// Which ninth of the image `pixel` is in: "top-left corner", "top edge", "top-right corner", "left
// edge", "centre", "right edge", "bottom-left corner", "bottom edge", "bottom-right corner"
// (thirds of the width and height).
std::string ImageRegionName(const Eigen::Vector2d& pixel, int width, int height);

}  // namespace legtrack
