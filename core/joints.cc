#include "core/joints.h"

#include <cmath>

namespace legtrack {

int JointIndexFromName(std::string_view name) {
  for (int i = 0; i < kNumJoints; ++i) {
    if (kJointNames[i] == name) return i;
  }
  return -1;
}

PoseParameters LegPose::ToParameters() const {
  PoseParameters p;
  p.head<3>() = world_from_pelvis.translation;
  p.segment<3>(3) = world_from_pelvis.RotationVector();
  p.tail<kNumJoints>() = angles;
  return p;
}

LegPose LegPose::FromParameters(const PoseParameters& p) {
  LegPose pose;
  pose.world_from_pelvis = Rigid3d::FromRotationVector(p.segment<3>(3), p.head<3>());
  pose.angles = p.tail<kNumJoints>();
  return pose;
}

std::array<JointLimit, kNumJoints> LiteratureJointLimits() {
  const double d = M_PI / 180.0;
  const std::array<JointLimit, 6> leg = {{
      {-30 * d, 120 * d},  // hip_flexion: extension 30, flexion 120
      {-45 * d, 30 * d},   // hip_adduction: abduction 45, adduction 30
      {-45 * d, 45 * d},   // hip_rotation: external 45, internal 45
      {-10 * d, 135 * d},  // knee_angle: 10 hyperextension allowance, flexion 135
      {-50 * d, 20 * d},   // ankle_angle: plantarflexion 50, dorsiflexion 20
      {-15 * d, 35 * d},   // subtalar_angle: eversion 15, inversion 35
  }};
  std::array<JointLimit, kNumJoints> limits;
  for (int i = 0; i < 6; ++i) limits[i] = limits[i + 6] = leg[i];
  return limits;
}

}  // namespace legtrack
