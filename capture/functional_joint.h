// Functional joint centres: the centre of rotation between two segments from their markers' motion,
// by SCoRE (symmetrical centre of rotation estimation; Ehrig, Taylor, Duda, Heller, "A survey of
// formal methods for determining the centre of rotation of ball joints", J Biomech 39:2798-2809,
// 2006). For a marker set without the pelvis markers of a hip regression, or as an alternative to it.
//
// SCoRE and its rotational counterpart for hinge axes, as least-squares problems over the clusters'
// per-frame rigid fits, and when they are well posed (`conditioning` against `min_conditioning`):
// docs/METHODS.md#capture-functional-joint-centres-and-axes-capturefunctional_jointh.
//
// Units: metres, radians. Frames: the recording's world.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "capture/marker_recording.h"
#include "core/rigid.h"  // FitRigidTransform

namespace legtrack {

struct FunctionalJointOptions {
  // Frames used: those in which both clusters have >= 3 valid markers not on one line. At least this
  // many (>= 3).
  // Default 30.
  int min_frames = 30;
  // Smallest accepted ratio of the smallest to the largest singular value of the SCoRE system (> 0).
  // Default 0.01: on simulated walking (hip flexion -20..+30 deg, adduction +-8 deg) it is about 0.05,
  // for a pure hinge 0.
  double min_conditioning = 0.01;
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

struct FunctionalJointCentre {
  // The centre in each cluster's reference shape (the positions of its markers in `reference_frame_a`
  // / `_b`, world coordinates of that frame), m.
  Eigen::Vector3d centre_in_a_reference = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre_in_b_reference = Eigen::Vector3d::Zero();
  int reference_frame_a = -1, reference_frame_b = -1;
  // Per recording frame: the centre in the world (midpoint of both sides; NaN in frames not used).
  std::vector<Eigen::Vector3d> centre_in_world;
  int num_frames = 0;          // frames used
  double rms_residual = 0.0;   // m, RMS distance between the two sides over the frames used
  double conditioning = 0.0;   // smallest / largest singular value of the system
  std::string BriefReport() const;
};

// A prior for the SCoRE centre (EstimateFunctionalJointCentre): a guess of the centre in the world per
// recording frame (NaN where none; e.g. a model's joint centre at a first IK), carried into each
// cluster's reference as the mean over the frames used, and a weight: the SCoRE normal equations get
// weight x (number of frames used) x identity toward it (Tikhonov). Walking flexes the hip about
// one axis mostly, which leaves the centre's position along that axis weakly determined
// (conditioning 0.03-0.05): a weight of 0.01 holds the guess there, and pulls the better determined
// directions too, by about a fifth of the guess' offset there on hinge-like walking (+-25 deg of
// flexion; tests/capture/functional_joint_test.cc APriorHoldsTheCentreAlongAHinge).
struct FunctionalJointPrior {
  std::vector<Eigen::Vector3d> centre_in_world;
  double weight = 0.01;  // >= 0
};

// The SCoRE centre between the clusters `markers_a` and `markers_b` (marker columns of `recording`,
// >= 3 each). With a prior, the conditioning test applies to the regularised system. InputError naming the recording when a cluster never has 3 valid markers, when fewer
// than options.min_frames frames are usable, or when the motion does not determine the centre.
FunctionalJointCentre EstimateFunctionalJointCentre(const MarkerRecording& recording, const std::vector<int>& markers_a,
                                                    const std::vector<int>& markers_b,
                                                    const FunctionalJointOptions& options = {},
                                                    const FunctionalJointPrior* prior = nullptr);

struct FunctionalHingeAxis {
  // The unit axis in each cluster's reference shape (world coordinates of `reference_frame_a` / `_b`);
  // its sign is arbitrary.
  Eigen::Vector3d axis_in_a_reference = Eigen::Vector3d::UnitY();
  Eigen::Vector3d axis_in_b_reference = Eigen::Vector3d::UnitY();
  // A point of the axis in each reference: the SCoRE equations (EstimateFunctionalJointCentre) solved
  // by least squares without their null direction (the axis, along which a hinge's centre is
  // undetermined), the solution nearest the midpoint of the two clusters' reference centroids.
  Eigen::Vector3d point_in_a_reference = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_in_b_reference = Eigen::Vector3d::Zero();
  int reference_frame_a = -1, reference_frame_b = -1;
  // Per recording frame, the axis in the world: a point (midpoint of the two clusters' copies) and
  // the unit direction (mean of the two copies, sign of cluster A's); NaN in frames not used.
  std::vector<Eigen::Vector3d> point_in_world;
  std::vector<Eigen::Vector3d> axis_in_world;
  // RMS distance between the two clusters' copies of the axis point over the frames used (m).
  double point_rms_residual = 0.0;
  int num_frames = 0;         // frames used
  // RMS over the frames used of the angle between the axis carried by cluster A and by cluster B
  // (radians): 0 for an exact hinge, larger for off-axis motion and soft-tissue artefact.
  double rms_residual = 0.0;
  // Range of the rotation of B relative to A over the frames used (radians, largest angle from the
  // reference pose): a small range leaves the axis undetermined.
  double rotation_range = 0.0;
  std::string BriefReport() const;
};

// The hinge axis between the clusters `markers_a` and `markers_b` (as EstimateFunctionalJointCentre).
// InputError naming the recording when a cluster never has 3 valid markers, when fewer than
// options.min_frames frames are usable, or when the rotation range is below `min_rotation_range`
// (radians, > 0).
FunctionalHingeAxis EstimateFunctionalHingeAxis(const MarkerRecording& recording, const std::vector<int>& markers_a,
                                                const std::vector<int>& markers_b, double min_rotation_range,
                                                const FunctionalJointOptions& options = {});


}  // namespace legtrack
