// Sphere-fit joint centres and cylinder-fit joint axes over a trial, started from a first IK: the
// joint estimates of AddBiomechanics' IK (its engine's MarkerFitter: SphereFitJointCenterProblem,
// CylinderFitJointAxisProblem, computeJointConfidences), re-implemented from its description here,
// as an alternative to SCoRE and the rotational hinge-axis fit (capture/functional_joint.h).
//
// The sphere and cylinder losses, their adaptive gradient steps, the weights from the losses, the
// cylinder's starting direction and the differences from AddBiomechanics on purpose:
// docs/METHODS.md#capture-addbiomechanics-joint-fits-capturejoint_fith.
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
  // Weights from losses (AddBiomechanics' values; docs/METHODS.md).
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

// The residual weights of a joint's two candidate terms (docs/METHODS.md); one of them is 0.
struct JointFitWeights {
  double sphere = 0.0;    // multiplies (c_model - c_sphere)
  double cylinder = 0.0;  // multiplies (I - a a^T)(c_model - p_cylinder)
};
JointFitWeights JointFitWeightsFromLosses(double sphere_loss, double cylinder_loss, double variability,
                                          const SphereCylinderFitOptions& options = {});

}  // namespace legtrack
