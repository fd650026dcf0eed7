// The leg model as data: segments in a tree rooted at the pelvis, 12 revolute joints, a surface mesh
// whose every vertex belongs to one segment, markers on segments, joint limits and shape parameters.
//
// Frames (all right-handed, metres):
// - Pelvis frame: origin midway between the two hip joint centres, x forward, y to the subject's
//   left, z up when the pelvis stands upright. world_from_pelvis is the root of the chain.
// - Segment frame: origin at the segment's proximal joint centre (the point all of its joint axes
//   pass through), orientation `rotation_in_parent` relative to its parent at the zero pose. In the
//   generated models every segment frame is parallel to the pelvis frame at the zero pose.
// - Zero pose: all 12 angles 0. For the generated models: standing, legs straight down, feet flat
//   and pointing forward (x), soles at z = -standing_height in the pelvis frame.
//
// Chain (paper eq. 3, product of exponentials). A segment k with parent p and joints 1..n moves as
//   parent_from_k(theta) = [R0_k * Exp(theta_1 a_1) * ... * Exp(theta_n a_n) | o_k]
// where o_k is `origin_in_parent` (the joint centre), R0_k = Exp(`rotation_in_parent`) and a_i is
// the joint's unit `axis` in the frame reached after R0_k and the joints before it (a body-fixed
// sequence, as OpenSim's CustomJoint applies its rotation axes). Every axis passes through o_k, so
// each joint is a zero-pitch twist. Composed from the pelvis this is exactly eq. (3):
//   X' = exp(xi^) exp(theta_1 xi_1^) ... exp(theta_n xi_n^) X,  xi_j = Ad(pelvis_from_J_j(0)) (a_j, 0)
// with J_j the frame the joint's axis is given in, and exp(xi^) = world_from_pelvis.
//
// Mirroring: a left joint's axis is -M a_right and its centre M c_right (M = diag(1, -1, 1), the
// reflection across the sagittal plane; axes are pseudo-vectors), so each angle keeps its anatomical
// sign on both sides (core/joints.h lists the signs).
//
// Shape parameters (for fitting the model to a subject). A segment with `scaling` contributes two:
// its length L and girth G. Relative to the reference values stored with the model, the segment's
// surface points and markers, and its children's joint centres, are scaled in the segment frame by
//   S = (G / G_ref) I + (L / L_ref - G / G_ref) a a^T,   a = the unit `length_axis`
// (the OpenSim Scale tool's idea, with one scale along the segment and one across it). Joint axes
// are not scaled. The reference shape is S = I for every segment.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/joints.h"
#include "core/rigid.h"
#include "core/tri_mesh.h"
#include "model/anthropometry.h"

namespace legtrack {

// One revolute joint of a segment, in chain order.
struct JointDefinition {
  std::string name;  // one of kJointNames
  // Axis in the segment's joint frame (see the file comment); need not be normalised exactly (the
  // model normalises it), its norm must be within 1e-3 of 1.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
  JointLimit limit;  // radians, lower <= upper

  friend bool operator==(const JointDefinition& a, const JointDefinition& b) {
    return a.name == b.name && a.axis == b.axis && a.limit.lower == b.limit.lower &&
           a.limit.upper == b.limit.upper;
  }
};

// Shape parameters of one segment (see the file comment).
struct SegmentScaling {
  Eigen::Vector3d length_axis = -Eigen::Vector3d::UnitZ();  // unit, in the segment frame
  double length = 0.0;  // m, > 0: reference length (e.g. hip to knee centre for a thigh)
  double girth = 0.0;   // m, > 0: reference circumference (e.g. mid-thigh)

  friend bool operator==(const SegmentScaling&, const SegmentScaling&) = default;
};

struct SegmentDefinition {
  std::string name;
  std::string parent;  // "" for the root (the pelvis, which must come first)
  Eigen::Vector3d origin_in_parent = Eigen::Vector3d::Zero();    // joint centre, parent frame, m
  Eigen::Vector3d rotation_in_parent = Eigen::Vector3d::Zero();  // rotation vector, rad
  std::vector<JointDefinition> joints;                           // chain order, at most 3
  std::optional<SegmentScaling> scaling;

  friend bool operator==(const SegmentDefinition&, const SegmentDefinition&) = default;
};

// A skin marker on a segment.
struct MarkerDefinition {
  std::string name;
  std::string segment;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // in the segment frame, reference shape, m

  friend bool operator==(const MarkerDefinition&, const MarkerDefinition&) = default;
};

// Triangle mesh of the whole model, one closed surface per segment: a core/tri_mesh.h mesh, so the
// rasteriser and the PLY writer take it as it is, with each vertex bound to a segment.
//   vertices:  positions in the pelvis frame at the zero pose and reference shape, m.
//   triangles: vertex indices, counter-clockwise seen from outside (normals point out). All three
//              vertices of a triangle belong to one segment, its `segment`; LegModel::FromDefinition
//              sets that from vertex_segment (a reader need not).
struct SurfaceMesh : TriMesh {
  // Segment index (into LegModelDefinition::segments) of each vertex.
  std::vector<int> vertex_segment;

  friend bool operator==(const SurfaceMesh&, const SurfaceMesh&) = default;
};

// Everything a model file holds.
struct LegModelDefinition {
  std::string name = "leg_model";
  std::vector<SegmentDefinition> segments;  // root first, every parent before its children
  std::vector<MarkerDefinition> markers;
  SurfaceMesh mesh;
  // Pelvis height above the floor at the zero pose with the feet flat (m); used for StandingPose().
  double standing_height = 0.0;
  // The measures a generated model was built from (provenance; unused by the kinematics).
  std::optional<AnthropometricMeasures> anthropometry;

  friend bool operator==(const LegModelDefinition&, const LegModelDefinition&) = default;
};

// Immutable, validated model with the derived data the kinematics needs. Thread-safe to share:
// every posing function takes a const LegModel& and a per-thread LegState (model/kinematics.h).
class LegModel {
 public:
  static constexpr int kMaxJointsPerSegment = 3;

  // Validates and derives. InputError naming the segment/joint/marker and the rule on bad data
  // (missing or repeated joint, unknown parent or segment, parent after child, bad axis, limits,
  // non-positive scaling, mesh index or segment out of range). `where` prefixes messages (file name).
  static LegModel FromDefinition(LegModelDefinition definition, const std::string& where = "");

  const LegModelDefinition& definition() const { return definition_; }
  const std::string& name() const { return definition_.name; }

  int num_segments() const { return static_cast<int>(segments_.size()); }
  const std::string& segment_name(int segment) const { return definition_.segments[segment].name; }
  // Index of a segment by name, or -1.
  int SegmentIndex(const std::string& name) const;
  int segment_parent(int segment) const { return segments_[segment].parent; }

  int num_vertices() const { return static_cast<int>(vertex_segment_.size()); }
  int num_triangles() const { return static_cast<int>(definition_.mesh.triangles.size()); }
  // Triangles with their segment (MeshTriangle::segment, the segment of their vertices).
  const std::vector<MeshTriangle>& triangles() const { return definition_.mesh.triangles; }
  const std::vector<int>& vertex_segment() const { return vertex_segment_; }
  // Vertex in its segment's frame at the reference shape (m).
  const std::vector<Eigen::Vector3d>& vertices_in_segment() const { return vertices_in_segment_; }

  int num_markers() const { return static_cast<int>(definition_.markers.size()); }
  const MarkerDefinition& marker(int i) const { return definition_.markers[i]; }
  int marker_segment(int i) const { return marker_segment_[i]; }
  // Index of a marker by name, or -1.
  int MarkerIndex(const std::string& name) const;

  // Joint limits in kJointNames order (radians), as the model file gives them.
  const std::array<JointLimit, kNumJoints>& joint_limits() const { return limits_; }
  bool WithinLimits(const JointAngles& angles) const;
  // Each angle clamped into its limits.
  JointAngles ClampToLimits(const JointAngles& angles) const;
  // Segment moved by a joint (JointIndex).
  int joint_segment(int joint) const { return joint_segment_[joint]; }

  // pelvis_from_segment at the zero pose and reference shape.
  const Rigid3d& pelvis_from_segment_zero(int segment) const { return segments_[segment].pelvis_from_segment_zero; }
  // Zero-pose twist of a joint in the pelvis frame, (omega, v) (the xi_j of eq. 3).
  Vector6d JointTwistZero(int joint) const;
  // Zero pose standing on the floor: world_from_pelvis = translation (0, 0, standing_height).
  LegPose StandingPose() const;

  // Shape parameters: two per scaled segment, [length, girth] in segment order (metres).
  int num_shape_parameters() const { return static_cast<int>(shape_names_.size()); }
  // "thigh_r.length", "thigh_r.girth", ...
  const std::vector<std::string>& shape_parameter_names() const { return shape_names_; }
  // The reference values (those the mesh and markers were built at).
  const Eigen::VectorXd& reference_shape() const { return reference_shape_; }

  // Derived per-segment data, for model/kinematics.cc.
  struct SegmentData {
    int parent = -1;
    Eigen::Matrix3d rotation_in_parent = Eigen::Matrix3d::Identity();  // R0
    Eigen::Vector3d origin_in_parent = Eigen::Vector3d::Zero();       // o, reference shape
    int num_joints = 0;
    std::array<int, kMaxJointsPerSegment> joints{};                    // JointIndex, chain order
    std::array<Eigen::Vector3d, kMaxJointsPerSegment> axes{};          // unit axes
    // Joints between the pelvis and this segment (all of its ancestors' and its own).
    int num_chain_joints = 0;
    std::array<int, kNumJoints> chain_joints{};
    // Segments from this one up to the root's child (this one first); their origins move with
    // their parents' shape.
    std::vector<int> path;
    int shape_index = -1;  // index of this segment's length parameter (girth = +1), -1 if unscaled
    Eigen::Vector3d length_axis = -Eigen::Vector3d::UnitZ();
    Rigid3d pelvis_from_segment_zero;
  };
  const SegmentData& segment_data(int segment) const { return segments_[segment]; }

 private:
  LegModel() = default;

  LegModelDefinition definition_;
  std::vector<SegmentData> segments_;
  std::vector<int> vertex_segment_;
  std::vector<Eigen::Vector3d> vertices_in_segment_;
  std::vector<int> marker_segment_;
  std::array<JointLimit, kNumJoints> limits_{};
  std::array<int, kNumJoints> joint_segment_{};
  std::vector<std::string> shape_names_;
  Eigen::VectorXd reference_shape_;
};

// The sagittal-plane reflection M = diag(1, -1, 1) of a pose: right and left angles swapped and
// world_from_pelvis replaced by M world_from_pelvis M. For a left/right symmetric model the mirrored
// pose puts every point at M times its mirror image's position.
LegPose MirrorPose(const LegPose& pose);

}  // namespace legtrack
