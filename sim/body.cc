#include "sim/body.h"

#include <algorithm>
#include <cmath>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/rigid.h"
#include "render/mesh.h"

namespace legtrack {
namespace {

constexpr double kMaxAbduction = 2.8;

Eigen::Matrix3d RotX(double a) { return ExpSO3(Eigen::Vector3d(a, 0, 0)); }
Eigen::Matrix3d RotY(double a) { return ExpSO3(Eigen::Vector3d(0, a, 0)); }

}  // namespace

namespace {
constexpr EnumName<UpperBodyPart> kUpperBodyPartNames[] = {
    {UpperBodyPart::kTrunk, "trunk"},         {UpperBodyPart::kNeck, "neck"},
    {UpperBodyPart::kHead, "head"},           {UpperBodyPart::kUpperArmR, "upper_arm_r"},
    {UpperBodyPart::kForearmR, "forearm_r"},  {UpperBodyPart::kHandR, "hand_r"},
    {UpperBodyPart::kUpperArmL, "upper_arm_l"}, {UpperBodyPart::kForearmL, "forearm_l"},
    {UpperBodyPart::kHandL, "hand_l"},
};
}  // namespace

const char* UpperBodyPartToString(UpperBodyPart part) { return EnumToName(kUpperBodyPartNames, part); }

UpperBodyPart StringToUpperBodyPart(const std::string& name, const std::string& where) {
  return EnumFromName(kUpperBodyPartNames, name, where, "upper body part");
}

void ArmPoseFromLegs(const SubjectOptions& o, const JointAngles& a, ArmPose* right, ArmPose* left) {
  const double swing = o.arm_swing_gain * 0.5 * (a[kHipFlexionL] - a[kHipFlexionR]);
  const double abduction = std::min(
      kMaxAbduction, o.arm_rest_abduction + o.arm_raise_gain * std::max(0.0, -0.5 * (a[kHipAdductionR] + a[kHipAdductionL])));
  const double elbow = o.elbow_flexion * (1.0 - abduction / kMaxAbduction);
  *right = {swing, abduction, elbow};
  *left = {-swing, abduction, elbow};
}

LegPose PoseAtTime(const Motion& motion, double t) {
  LEGTRACK_CHECK(!motion.poses.empty()) << "empty motion";
  const std::vector<double>& times = motion.times;
  if (t <= times.front()) return motion.poses.front();
  if (t >= times.back()) return motion.poses.back();
  const size_t i = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  const double w = (t - times[i]) / (times[i + 1] - times[i]);
  const LegPose& p0 = motion.poses[i];
  const LegPose& p1 = motion.poses[i + 1];
  LegPose pose;
  pose.angles = (1.0 - w) * p0.angles + w * p1.angles;
  pose.world_from_pelvis.translation =
      (1.0 - w) * p0.world_from_pelvis.translation + w * p1.world_from_pelvis.translation;
  const Eigen::Vector3d delta = LogSO3(p0.world_from_pelvis.rotation.transpose() * p1.world_from_pelvis.rotation);
  pose.world_from_pelvis.rotation = p0.world_from_pelvis.rotation * ExpSO3(w * delta);
  return pose;
}

SubjectBody::SubjectBody(const LegModel& model, const SubjectOptions& options) : model_(model), options_(options) {
  triangles_ = model.triangles();
  for (int s = 0; s < model.num_segments(); ++s) {
    segment_names_.push_back(model.segment_name(s));
    albedo_.push_back(options.suit_rgb);
  }
  for (int p = 0; p < kNumUpperBodyParts; ++p) {
    const auto part = static_cast<UpperBodyPart>(p);
    segment_names_.push_back(UpperBodyPartToString(part));
    const bool skin = part == UpperBodyPart::kNeck || part == UpperBodyPart::kHead || part == UpperBodyPart::kHandR ||
                      part == UpperBodyPart::kHandL;
    albedo_.push_back(skin ? options.skin_rgb : options.top_rgb);
  }
  if (!options.upper_body) return;

  const double h = options.measures.height;
  const double pelvis_height = model.definition().standing_height;  // hip centres above the floor
  // Top of the pelvis surface (pelvis frame z): the trunk starts a little below it, so the two overlap.
  double pelvis_top = 0.0;
  for (int v = 0; v < model.num_vertices(); ++v) {
    if (model.vertex_segment()[v] == 0) pelvis_top = std::max(pelvis_top, model.definition().mesh.vertices[v].z());
  }
  const double shoulder_z = 0.818 * h - pelvis_height;  // pelvis frame
  const double trunk_half_width = 0.095 * h, trunk_half_depth = 0.06 * h;
  const double trunk_bottom = pelvis_top - 0.02 * h;
  const double arm_radius = 0.024 * h;
  upper_arm_length_ = 0.186 * h;
  forearm_length_ = 0.146 * h;
  shoulder_r_ = Eigen::Vector3d(0.0, -(trunk_half_width + arm_radius + 0.004 * h), shoulder_z - 0.035 * h);

  const int first_upper_segment = model.num_segments();
  auto add = [&](UpperBodyPart part, TriMesh mesh) {
    Part p{part, static_cast<int>(upper_vertices_.size()), static_cast<int>(mesh.vertices.size())};
    const int offset = model.num_vertices() + p.first_vertex;
    for (const MeshTriangle& t : mesh.triangles) {
      triangles_.emplace_back(t[0] + offset, t[1] + offset, t[2] + offset, first_upper_segment + static_cast<int>(part));
    }
    upper_vertices_.insert(upper_vertices_.end(), mesh.vertices.begin(), mesh.vertices.end());
    parts_.push_back(p);
  };
  // Trunk: an elliptic capsule from below the pelvis top to the shoulders (its cap rounds them).
  {
    const double length = std::max(0.05, shoulder_z - trunk_half_width * 0.6 - trunk_bottom);
    TriMesh trunk = MakeCapsule(Eigen::Vector3d(0, 0, trunk_bottom), trunk_half_width, length, 32, 6, 10);
    for (auto& v : trunk.vertices) {
      v.x() *= trunk_half_depth / trunk_half_width;
      // Flatten the caps so the shoulders are broad and the waist closes over the pelvis.
      if (v.z() > trunk_bottom + length) v.z() = trunk_bottom + length + 0.6 * (v.z() - trunk_bottom - length);
      if (v.z() < trunk_bottom) v.z() = trunk_bottom + 0.25 * (v.z() - trunk_bottom);
    }
    add(UpperBodyPart::kTrunk, trunk);
  }
  add(UpperBodyPart::kNeck, MakeCapsule(Eigen::Vector3d(0, 0, shoulder_z - 0.03 * h), 0.028 * h,
                                                0.87 * h - pelvis_height - (shoulder_z - 0.03 * h), 16, 3, 3));
  const double head_radius = 0.062 * h;
  TriMesh head = MakeIcosphere(Eigen::Vector3d(0.01 * h, 0, h - pelvis_height - head_radius * 1.05),
                                               head_radius, 3);
  for (auto& v : head.vertices) v.z() = (h - pelvis_height - head_radius * 1.05) + 1.1 * (v.z() - (h - pelvis_height - head_radius * 1.05));
  add(UpperBodyPart::kHead, head);
  // Arm parts hang along -z from their proximal joint (frame origin).
  for (int side = 0; side < 2; ++side) {
    const int base = side == 0 ? static_cast<int>(UpperBodyPart::kUpperArmR) : static_cast<int>(UpperBodyPart::kUpperArmL);
    add(static_cast<UpperBodyPart>(base),
        MakeCapsule(Eigen::Vector3d(0, 0, -upper_arm_length_), arm_radius, upper_arm_length_, 20, 4, 6));
    add(static_cast<UpperBodyPart>(base + 1),
        MakeCapsule(Eigen::Vector3d(0, 0, -forearm_length_), 0.02 * h, forearm_length_, 20, 4, 6));
    add(static_cast<UpperBodyPart>(base + 2),
        MakeCapsule(Eigen::Vector3d(0, 0, -0.07 * h), 0.017 * h, 0.07 * h, 12, 3, 2));
  }
}

void SubjectBody::Pose(const LegPose& pose, LegState* state, std::vector<Eigen::Vector3d>* out) const {
  UpdateKinematics(model_, pose, state);
  out->resize(num_vertices());
  PoseVertices(model_, *state, std::span(*out).first(model_.num_vertices()));
  if (parts_.empty()) return;
  ArmPose arm[2];
  ArmPoseFromLegs(options_, pose.angles, &arm[0], &arm[1]);
  const Rigid3d& world_from_pelvis = pose.world_from_pelvis;
  Rigid3d frames[kNumUpperBodyParts];
  frames[0] = frames[1] = frames[2] = world_from_pelvis;
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? -1.0 : 1.0;  // Rx(+a) moves a hanging hand towards +y: right arm -a
    const Eigen::Vector3d shoulder(shoulder_r_.x(), side == 0 ? shoulder_r_.y() : -shoulder_r_.y(), shoulder_r_.z());
    // Flexion forward is a rotation about -y (hand towards +x); abduction about -x (right) or +x (left).
    const Rigid3d pelvis_from_upper(RotX(sign * arm[side].shoulder_abduction) * RotY(-arm[side].shoulder_flexion), shoulder);
    const Rigid3d upper_from_fore(RotY(-arm[side].elbow_flexion), Eigen::Vector3d(0, 0, -upper_arm_length_));
    const Rigid3d fore_from_hand(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -forearm_length_));
    const int base = side == 0 ? static_cast<int>(UpperBodyPart::kUpperArmR) : static_cast<int>(UpperBodyPart::kUpperArmL);
    frames[base] = world_from_pelvis * pelvis_from_upper;
    frames[base + 1] = frames[base] * upper_from_fore;
    frames[base + 2] = frames[base + 1] * fore_from_hand;
  }
  const int offset = model_.num_vertices();
  for (const Part& p : parts_) {
    const Rigid3d& f = frames[static_cast<int>(p.part)];
    for (int i = 0; i < p.num_vertices; ++i) {
      (*out)[offset + p.first_vertex + i] = f * upper_vertices_[p.first_vertex + i];
    }
  }
}

}  // namespace legtrack
