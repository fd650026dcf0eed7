// Sphere-fit joint centres and cylinder-fit joint axes over a trial, started from a first IK: the
// joint estimates of AddBiomechanics' IK (its engine's MarkerFitter: SphereFitJointCenterProblem,
// CylinderFitJointAxisProblem, computeJointConfidences), re-implemented from its description here,
// as an alternative to SCoRE and the rotational hinge-axis fit (capture/functional_joint.h).
//
// Both fit every marker of the joint's two segments at once (parent and child together, not one
// cluster in the other's frame), in the world, with one unknown per frame for where the joint is:
// - Sphere: a centre c(f) per frame and a radius r_j per marker, constant over the trial;
//     loss = sum_f sum_j (r_j^2 - |c(f) - m_j(f)|^2)^2 + s_c sum_f |c(f) - c(f-1)|^2
//   (m^4 units; s_c = 0.1 "to tie break"). Started at c(f) = the model's joint centre at the first
//   IK's pose, r_j = the mean distance of marker j from it.
// - Cylinder: a line per frame (point p(f), unit direction a(f)) and two radii per marker, its distance
//   from the line (rp_j) and along it from p(f) (ra_j):
//     loss = sum_f sum_j [(rp_j^2 - |d - (d.a) a|^2)^2 + (ra_j^2 - (d.a)^2)^2],  d = p(f) - m_j(f),
//          + k sum_f |p(f) - c(f)|^2 + s_a sum_f |a(f) - a(f-1)|^2 + s_p sum_f |p(f) - p(f-1)|^2
//   with c(f) the sphere fit's centres (k = 0.01, s_a = 1, s_p = 0). Started at p(f) = the model's
//   joint centre at the first IK's pose and a(f) = an initial direction per frame, the radii at their
//   means.
// Both are minimised as AddBiomechanics does, by a fixed number of per-coordinate adaptive gradient
// steps (`iterations`, 500): step -lr g / A with A the running sum of squared gradients (started at 1
// for the sphere, accumulated on accepted steps only; at 0.001 for the cylinder, accumulated on every
// step), lr starting at 1, times 1.1 after a step that lowers the loss, halved and the step undone
// otherwise; the cylinder's directions are renormalised after each step (their gradient taken
// perpendicular to them). A fixed step count does not converge everywhere: where the markers do not
// determine the centre (along a hinge's axis) it stays near the first IK's, which is the point.
//
// Weights (JointFitWeightsFromLosses) follow from the losses per frame (L_s, L_c) and the markers'
// variability V (JointMarkerVariability): with V >= 3, the sphere's w_s = min(1, 0.01 / L_s) and the
// cylinder's w_c = min(0.5, 0.001 / L_c), and only one is kept: the cylinder's when L_c < 5 L_s, else
// the sphere's; with V < 3 (markers that hardly move relative to each other) no axis and
// w_s = min(0.1, 0.001 / L_s). They multiply the residual (w (c_model - c)), as in AddBiomechanics.
//
// The cylinder's initial direction is given by the caller. AddBiomechanics (nimblephysics
// CylinderFitJointAxisProblem) takes the log map of the joint's relative rotation (DART's
// Joint::getRelativeTransform: the child body in the parent body's frame, offset frames included),
// its coordinates in the PARENT BODY's frame, as a ground direction; below 0.1 rad the previous
// frame's, OpenSim's x axis at the start. That is not the joint's axis in the world (it is off by the
// parent body's orientation), yet the fits do not converge in 500 steps and their result depends on
// the start: capture/inverse_kinematics.h CylinderStartAxis reproduces it (the default) or passes the
// axis in the world; AddBiomechanics' start brought tier (a) against its IK closest (walking hip
// rotation 0.4-0.9 deg against 0.7-2.0 from the world axis, subtalar 0.6-1.6 against 1.1-3.2, with
// the free lumbar; tests/capture/convert_test.cc TierAWithAFreeLumbar).
// Differences from AddBiomechanics, on purpose: frames without a first-IK pose (flagged) are left
// out, and smoothing links only consecutive frames that are both in; the keep-centre term counts
// every frame (AddBiomechanics skips the first).
//
// Units: metres. Frames: the recording's world.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "capture/marker_recording.h"

namespace legtrack {

struct SphereCylinderFitOptions {
  int iterations = 500;              // adaptive gradient steps per fit (>= 1)
  double sphere_smoothing = 0.1;     // s_c (>= 0)
  double cylinder_keep_centre = 0.01;   // k (>= 0)
  double cylinder_axis_smoothing = 1.0;  // s_a (>= 0)
  double cylinder_point_smoothing = 0.0;  // s_p (>= 0)
  // Weights from losses (AddBiomechanics' values; see the file comment).
  double sphere_score = 0.01;        // > 0
  double cylinder_score = 0.001;     // > 0
  double max_sphere_weight = 1.0;    // > 0
  double max_cylinder_weight = 0.5;  // > 0
  double min_variability = 3.0;      // >= 0
  // Throws InputError naming the field ("joint_fit.iterations") when a value is out of range.
  void Validate() const;
};

// SphereCylinderFitOptions as declared fields (core/option_fields.h).
class OptionVisitor;
void VisitFields(SphereCylinderFitOptions& options, OptionVisitor& visit);

struct SphereFit {
  std::vector<Eigen::Vector3d> centre_in_world;  // per recording frame, NaN in frames not used
  std::vector<double> radii;                     // per marker given (NaN: never observed)
  int num_frames = 0;                            // frames used
  double initial_loss = 0.0;                     // per frame used, m^4
  double loss = 0.0;                             // per frame used, m^4
  std::string BriefReport() const;
};

struct CylinderFit {
  std::vector<Eigen::Vector3d> point_in_world;  // per recording frame, NaN in frames not used
  std::vector<Eigen::Vector3d> axis_in_world;   // unit, per recording frame, NaN in frames not used
  std::vector<double> perpendicular_radii, parallel_radii;  // per marker given
  int num_frames = 0;
  double initial_loss = 0.0;  // per frame used, m^4
  double loss = 0.0;          // per frame used, m^4
  std::string BriefReport() const;
};

// The sphere fit of the markers (recording columns) of a joint's two segments, started at
// `initial_centre` (per recording frame; a frame whose entry is not finite is not used). InputError
// naming the recording when fewer than 3 markers are ever observed in the frames used.
SphereFit FitJointCentreSphere(const MarkerRecording& recording, const std::vector<int>& markers,
                               const std::vector<Eigen::Vector3d>& initial_centre, const SphereCylinderFitOptions& options = {});

// The cylinder fit, started at the lines (initial_point, initial_axis) per recording frame and held
// near `keep_centre` (the sphere fit's centres); a frame is used where all three are finite. InputError
// as FitJointCentreSphere (2 markers needed).
CylinderFit FitJointAxisCylinder(const MarkerRecording& recording, const std::vector<int>& markers,
                                 const std::vector<Eigen::Vector3d>& initial_point,
                                 const std::vector<Eigen::Vector3d>& initial_axis,
                                 const std::vector<Eigen::Vector3d>& keep_centre, const SphereCylinderFitOptions& options = {});

// How much the markers move relative to each other, AddBiomechanics' way: over every pair of the
// markers, the square root of the SUM over the frames seeing both of the squared deviation of their
// distance from its mean, divided by that mean, summed (a sum, not a mean, over frames: it grows with
// the trial's length).
double JointMarkerVariability(const MarkerRecording& recording, const std::vector<int>& markers);

// The residual weights of a joint's two candidate terms (see the file comment); one of them is 0.
struct JointFitWeights {
  double sphere = 0.0;    // multiplies (c_model - c_sphere)
  double cylinder = 0.0;  // multiplies (I - a a^T)(c_model - p_cylinder)
};
JointFitWeights JointFitWeightsFromLosses(double sphere_loss, double cylinder_loss, double variability,
                                          const SphereCylinderFitOptions& options = {});

}  // namespace legtrack
