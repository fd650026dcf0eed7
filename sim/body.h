// The body the simulator draws: the ground-truth leg model (pelvis, thighs, shanks, feet) plus an
// upper body that real silhouettes include but the tracker's model does not: a trunk, neck, head and
// two arms (upper arm, forearm, hand) attached to the pelvis. The upper body moves with the pelvis and
// its arms follow the legs (ArmPoseFromLegs), so it is plausible for any motion, generated or read.
//
// Segment ids of the drawn mesh (the id buffers' and the colours' index): the leg model's segment
// indices 0 .. S-1 first (LegModel::SegmentIndex), then the upper-body parts S + UpperBodyPart.
// Triangle ids: the leg model's triangles first, in model order (so a triangle id below
// LegModel::num_triangles() is the model's triangle index), then the upper-body triangles.
//
// Upper-body proportions from standing height H (Drillis & Contini 1966 via Winter 2009 fig. 4.1):
// shoulder height 0.818 H, chin 0.870 H, head top H, shoulder breadth 0.259 H, upper arm 0.186 H,
// forearm 0.146 H, hand 0.108 H. Cross-sections are our estimates for a slim adult (trunk 0.19 H
// wide and 0.12 H deep, arm radius 0.024 H). Frames: pelvis frame of model/leg_model.h (x forward,
// y left, z up), metres.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/joints.h"
#include "core/tri_mesh.h"
#include "model/kinematics.h"
#include "model/leg_model.h"
#include "model/motion.h"
#include "sim/scenario.h"

namespace legtrack {

enum class UpperBodyPart : int {
  kTrunk = 0, kNeck, kHead, kUpperArmR, kForearmR, kHandR, kUpperArmL, kForearmL, kHandL,
};
inline constexpr int kNumUpperBodyParts = 9;
// "trunk", "neck", "head", "upper_arm_r", "forearm_r", "hand_r", "upper_arm_l", "forearm_l", "hand_l".
const char* UpperBodyPartToString(UpperBodyPart part);
// InputError naming `where`, listing the valid names, for another name.
UpperBodyPart StringToUpperBodyPart(const std::string& name, const std::string& where = "upper body part");

// Arm angles of one side, radians. Rest (all 0): hanging straight down. Shoulder flexion moves the
// hand forward (+x), abduction away from the body (sideways), elbow flexion bends the forearm forward.
struct ArmPose {
  double shoulder_flexion = 0.0;
  double shoulder_abduction = 0.0;
  double elbow_flexion = 0.0;
};

// The arms for a leg pose (SubjectOptions documents the gains):
//   flexion_r   = swing_gain * (hip_flexion_l - hip_flexion_r) / 2   (and mirrored for the left arm)
//   abduction   = rest_abduction + raise_gain * max(0, -(hip_adduction_r + hip_adduction_l) / 2),
//                 capped at 2.8 rad
//   elbow       = elbow_flexion * (1 - abduction / 2.8) (straighter arms when raised)
// so arms swing opposite to the legs in walking and go up with the legs apart in jumping jacks.
void ArmPoseFromLegs(const SubjectOptions& options, const JointAngles& angles, ArmPose* right, ArmPose* left);

// The pose of a motion at time t (seconds on the motion's clock): linear interpolation of the joint
// angles and the pelvis translation between the neighbouring frames, geodesic for the pelvis
// rotation; clamped to the first and last frame outside the motion. Requires a non-empty motion.
LegPose PoseAtTime(const Motion& motion, double t);

class SubjectBody {
 public:
  // Builds the upper-body meshes (rest pose) for `model` with `options` (upper_body false: none).
  SubjectBody(const LegModel& model, const SubjectOptions& options);

  const LegModel& model() const { return model_; }
  int num_leg_triangles() const { return model_.num_triangles(); }
  int num_triangles() const { return static_cast<int>(triangles_.size()); }
  int num_vertices() const { return static_cast<int>(model_.num_vertices() + upper_vertices_.size()); }
  // Every drawn triangle (leg model first), outward-oriented, with its segment id (see the file
  // comment).
  const std::vector<MeshTriangle>& triangles() const { return triangles_; }
  // Names by segment id: the leg model's segments, then the upper-body parts.
  const std::vector<std::string>& segment_names() const { return segment_names_; }
  // Whether a segment id belongs to the leg model.
  bool IsLegSegment(int32_t segment) const { return segment >= 0 && segment < model_.num_segments(); }
  // Albedo per segment id (RGB 0..255): suit, top or skin.
  const std::vector<std::array<int, 3>>& segment_albedo() const { return albedo_; }

  // Posed vertices in the world frame (leg model vertices first), metres. `state` is the caller's
  // per-thread workspace for the model.
  void Pose(const LegPose& pose, LegState* state, std::vector<Eigen::Vector3d>* vertices_in_world) const;

 private:
  struct Part {
    UpperBodyPart part;
    int first_vertex = 0, num_vertices = 0;
  };
  const LegModel& model_;
  SubjectOptions options_;
  std::vector<MeshTriangle> triangles_;
  std::vector<std::string> segment_names_;
  std::vector<std::array<int, 3>> albedo_;
  // Upper-body vertices in their part frames (trunk, neck, head: the pelvis frame; arm parts: the
  // frame of their proximal joint, hanging along -z).
  std::vector<Eigen::Vector3d> upper_vertices_;
  std::vector<Part> parts_;
  Eigen::Vector3d shoulder_r_ = Eigen::Vector3d::Zero();  // pelvis frame
  double upper_arm_length_ = 0.0, forearm_length_ = 0.0;
};

}  // namespace legtrack
