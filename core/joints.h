// The cross-stage naming of the pose: the 12 joint angles (OpenSim's names, DESIGN order) and the 6
// rigid root parameters, plus the pose value type every stage passes around.
//
// Sign conventions (anatomical on both sides; left-side axes are mirrored by the model):
//   hip_flexion    + flexion (thigh forward)        hip_adduction  + adduction (thigh toward midline)
//   hip_rotation   + internal rotation              knee_angle     + flexion (unlike gait2354/Hamner)
//   ankle_angle    + dorsiflexion                   subtalar_angle + inversion
// Root: world_from_pelvis, stored as pelvis_tx pelvis_ty pelvis_tz (metres, world frame, z up) and
// pelvis_rx pelvis_ry pelvis_rz (rotation vector, radians).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>

#include "core/rigid.h"

namespace legtrack {

constexpr int kNumJoints = 12;
constexpr int kNumRootParameters = 6;
constexpr int kNumPoseParameters = kNumRootParameters + kNumJoints;  // 18

enum JointIndex : int {
  kHipFlexionR = 0, kHipAdductionR, kHipRotationR, kKneeAngleR, kAnkleAngleR, kSubtalarAngleR,
  kHipFlexionL, kHipAdductionL, kHipRotationL, kKneeAngleL, kAnkleAngleL, kSubtalarAngleL,
};

inline constexpr std::array<std::string_view, kNumJoints> kJointNames = {
    "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r", "subtalar_angle_r",
    "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l", "subtalar_angle_l",
};

inline constexpr std::array<std::string_view, kNumRootParameters> kRootParameterNames = {
    "pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_rx", "pelvis_ry", "pelvis_rz",
};

// Index of a joint name in kJointNames, or -1.
int JointIndexFromName(std::string_view name);

using JointAngles = Eigen::Matrix<double, kNumJoints, 1>;         // radians, kJointNames order
using PoseParameters = Eigen::Matrix<double, kNumPoseParameters, 1>;  // root (6) then joints (12)

// The six joints of a leg as pairs of the two sides (JointIndex), with a title for pictures and tables.
struct JointKind {
  const char* title;
  int right, left;
};
inline constexpr std::array<JointKind, kNumJoints / 2> kJointKinds = {{
    {"hip flexion", kHipFlexionR, kHipFlexionL},
    {"hip adduction", kHipAdductionR, kHipAdductionL},
    {"hip rotation (internal +)", kHipRotationR, kHipRotationL},
    {"knee flexion", kKneeAngleR, kKneeAngleL},
    {"ankle dorsiflexion", kAnkleAngleR, kAnkleAngleL},
    {"subtalar inversion", kSubtalarAngleR, kSubtalarAngleL},
}};

// A full pose: the pelvis in the world and the 12 joint angles.
struct LegPose {
  Rigid3d world_from_pelvis;
  JointAngles angles = JointAngles::Zero();

  // [tx ty tz rx ry rz, angles...] as stored in files (kRootParameterNames then kJointNames).
  PoseParameters ToParameters() const;
  static LegPose FromParameters(const PoseParameters& parameters);
};

// Range of motion of one joint, radians.
struct JointLimit {
  double lower = 0.0;
  double upper = 0.0;
};

// Normal active range of motion from the American Academy of Orthopaedic Surgeons, "Joint Motion:
// Method of Measuring and Recording" (1965; reprinted 1988): hip flexion 120 deg / extension 30,
// abduction 45 / adduction 30, internal and external rotation 45; knee flexion 135 (extension to 0,
// we allow 10 deg of hyperextension for soft-tissue and marker noise); ankle dorsiflexion 20 /
// plantarflexion 50; subtalar inversion 35 / eversion 15 (the AAOS hindfoot values). Written into
// model YAML files by the generator; the model file, not this table, is what stages obey.
std::array<JointLimit, kNumJoints> LiteratureJointLimits();

}  // namespace legtrack
