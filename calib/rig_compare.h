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
// the largest difference of the distortion displacement over the reference image (pixels of the
// reference focal length, on a 17 x 13 grid of the reference camera's pixels, image corners
// included), which says what the coefficients' differences mean on the sensor.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/rig.h"
#include "core/rigid.h"

namespace legtrack::calib {

struct RigComparisonOptions {
  // Align the estimate to the reference by a rigid transform (file comment). Off: compare in the
  // rigs' own world frames.
  bool align = true;
};

struct CameraComparison {
  std::string camera;
  double fx_rel = 0, fy_rel = 0;  // (f_est - f_ref) / f_ref, signed
  Eigen::Vector2d principal_px = Eigen::Vector2d::Zero();  // c_est - c_ref, pixels
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();     // aligned centre_est - centre_ref, world axes
  double rotation_deg = 0;                                 // angle of the aligned rotation difference
  Vector5d distortion = Vector5d::Zero();                  // k1 k2 p1 p2 k3, est - ref
  double distortion_px = 0;  // largest distortion displacement difference over the image (file comment)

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
  double max_distortion_px = 0;
  // One line: cameras compared, the maxima.
  std::string BriefReport() const;
};

// InputError when the rigs share no camera name. The image sizes of a compared pair must agree
// (InputError naming the camera otherwise: the intrinsics would not be comparable).
RigComparison CompareRigs(const Rig& reference, const Rig& estimate, const RigComparisonOptions& options = {});

// The comparison as YAML (written atomically): the alignment, per camera every figure, the maxima.
void WriteRigComparison(const std::filesystem::path& path, const RigComparison& comparison);

}  // namespace legtrack::calib
