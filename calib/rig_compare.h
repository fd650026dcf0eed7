// Comparison of a calibrated rig with a reference rig (the ground truth of a synthetic session, or
// another calibration of the same cameras): `legtrack-calibrate compare TRUTH.yaml RIG.yaml`.
//
// Two calibrations of one rig agree only up to the choice of world frame, so the estimate is first
// moved into the reference's world by a rigid transform (rotation and translation; no scale: the
// target's geometry fixes it, and a scale error is an error to report, not to align away):
// - three or more cameras whose centres are not collinear: the least-squares rigid transform of the
//   estimated camera centres onto the reference ones (Kabsch / Umeyama without scale);
// - otherwise (one or two cameras, or centres on a line): the rotation is the chordal mean of the
//   cameras' rotation differences R_ref^T R_est, the translation then maps the centres' mean.
// RigComparisonOptions::align = false compares in the rigs' own world frames (both floor frames, say).
//
// Per camera (matched by name): focal length error relative to the reference (fx and fy), principal
// point error (pixels), camera centre error (mm, after the alignment), rotation error (degrees, angle
// of R_ref_aligned^T R_est, after the alignment) and the distortion: the coefficient differences and
// the largest difference of the distortion displacement, in pixels of the reference focal length,
// which says what the coefficients' differences mean on the sensor:
// - over the whole image: on a 17 x 13 grid of the reference camera's pixels, image corners
//   included, with the pixel where it is largest;
// - over the observed region, when the pixels at which the camera saw the target are given
//   (RigComparisonOptions::observed_pixels, e.g. ObservedPixels of the calibration's detections):
//   at those pixels and at the grid pixels inside their convex hull.
// The two differ when the views left parts of the image unseen: there the distortion is an
// extrapolation of the polynomial fitted over the seen part (k2 r^4 grows fast towards the image
// corners and is weakly constrained by central views: see the calibration report's standard
// deviations), so a large whole-image figure with a small observed one says "cover the image
// better", not "the calibration is wrong" over the region that was seen.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/rig.h"
#include "core/rigid.h"

namespace legtrack {

struct Detections;  // calib/detections.h

struct RigComparisonOptions {
  // Align the estimate to the reference by a rigid transform (file comment). Off: compare in the
  // rigs' own world frames.
  bool align = true;
  // Per camera name, the pixels (OpenCV convention) at which the camera saw the target, e.g. the
  // calibration's detected corners (ObservedPixels). Empty (default): no observed-region figures.
  // A camera without entries gets none either.
  std::map<std::string, std::vector<Eigen::Vector2d>> observed_pixels;
};

// Every detected corner (tags) or point (point targets) per camera name.
std::map<std::string, std::vector<Eigen::Vector2d>> ObservedPixels(const Detections& detections);

struct CameraComparison {
  std::string camera;
  double fx_rel = 0, fy_rel = 0;  // (f_est - f_ref) / f_ref, signed
  Eigen::Vector2d principal_px = Eigen::Vector2d::Zero();  // c_est - c_ref, pixels
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();     // aligned centre_est - centre_ref, world axes
  double rotation_deg = 0;                                 // angle of the aligned rotation difference
  Vector5d distortion = Vector5d::Zero();                  // k1 k2 p1 p2 k3, est - ref
  double distortion_px = 0;  // largest distortion displacement difference over the whole image (file comment)
  Eigen::Vector2d distortion_px_at = Eigen::Vector2d::Zero();  // the grid pixel where it is largest
  // Over the observed region (file comment); only when observed pixels were given for the camera.
  bool has_observed = false;
  int num_observed = 0;                 // observed pixels given
  double observed_hull_fraction = 0;    // area of their convex hull / image area
  double distortion_observed_px = 0;

  double FocalRel() const;  // max(|fx_rel|, |fy_rel|)
};

struct RigComparison {
  std::vector<CameraComparison> cameras;        // reference order, cameras in both rigs
  std::vector<std::string> only_in_reference;   // not compared
  std::vector<std::string> only_in_estimate;
  bool aligned = false;
  std::string alignment;             // "kabsch on N camera centres" | "mean rotation of N cameras" | "none"
  Rigid3d reference_from_estimate;   // the alignment (identity when not aligned)
  // Maxima over the compared cameras.
  double max_focal_rel = 0;
  double max_principal_px = 0;
  double max_centre_mm = 0;
  double max_rotation_deg = 0;
  double max_distortion_px = 0;           // over the whole image
  double max_distortion_observed_px = 0;  // over the observed regions (cameras with observed pixels)
  int num_observed_cameras = 0;           // cameras with observed pixels
  // One line: cameras compared, the maxima.
  std::string BriefReport() const;
};

// InputError when the rigs share no camera name. The image sizes of a compared pair must agree
// (InputError naming the camera otherwise: the intrinsics would not be comparable).
RigComparison CompareRigs(const Rig& reference, const Rig& estimate, const RigComparisonOptions& options = {});

// The comparison as YAML (written atomically): the alignment, per camera every figure, the maxima.
void WriteRigComparison(const std::filesystem::path& path, const RigComparison& comparison);

}  // namespace legtrack
