#include "model/leg_model.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/text.h"

namespace legtrack {
namespace {

std::string Prefix(const std::string& where) { return where.empty() ? "leg model" : where; }

// ThrowInputError for `field` of the model named `at`.
[[noreturn]] void Fail(const std::string& at, const std::string& field, const std::string& problem,
                       const std::string& hint = "") {
  ThrowInputError(at + " (" + field + ")", problem, hint);
}

// The mesh step of LegModel::FromDefinition: every vertex has a segment in range and a finite position,
// every triangle vertex indices in range, all of one segment, which becomes its `segment`. The vertices
// in their segments' frames (reference shape) into *vertices_in_segment.
void BindMesh(const std::string& at, const LegModel& model, SurfaceMesh* mesh,
              std::vector<Eigen::Vector3d>* vertices_in_segment) {
  if (mesh->vertex_segment.size() != mesh->vertices.size()) {
    Fail(at, "mesh", "every vertex needs a segment id (" + std::to_string(mesh->vertices.size()) + " vertices, " +
                         std::to_string(mesh->vertex_segment.size()) + " segment ids)");
  }
  const int num_segments = model.num_segments();
  vertices_in_segment->resize(mesh->vertices.size());
  for (size_t i = 0; i < mesh->vertices.size(); ++i) {
    const int s = mesh->vertex_segment[i];
    if (s < 0 || s >= num_segments) {
      Fail(at, "mesh vertex " + std::to_string(i),
           "segment id " + std::to_string(s) + " out of range [0, " + std::to_string(num_segments) + ")");
    }
    if (!mesh->vertices[i].allFinite()) Fail(at, "mesh vertex " + std::to_string(i), "non-finite position");
    (*vertices_in_segment)[i] = model.segment_data(s).pelvis_from_segment_zero.Inverse() * mesh->vertices[i];
  }
  for (size_t t = 0; t < mesh->triangles.size(); ++t) {
    MeshTriangle& tri = mesh->triangles[t];
    for (int c = 0; c < 3; ++c) {
      if (tri[c] < 0 || tri[c] >= static_cast<int>(mesh->vertices.size())) {
        Fail(at, "mesh triangle " + std::to_string(t), "vertex index " + std::to_string(tri[c]) + " out of range");
      }
    }
    const int s = mesh->vertex_segment[tri[0]];
    if (mesh->vertex_segment[tri[1]] != s || mesh->vertex_segment[tri[2]] != s) {
      Fail(at, "mesh triangle " + std::to_string(t), "its vertices belong to different segments",
           "Each segment's surface must be a separate closed mesh");
    }
    tri.segment = s;
  }
}

// The marker step of LegModel::FromDefinition: each marker's segment index (names checked).
std::vector<int> MarkerSegments(const std::string& at, const LegModelDefinition& definition) {
  const auto& segs = definition.segments;
  std::vector<int> marker_segment;
  for (size_t m = 0; m < definition.markers.size(); ++m) {
    const MarkerDefinition& mk = definition.markers[m];
    int s = -1;
    for (size_t k = 0; k < segs.size(); ++k) {
      if (segs[k].name == mk.segment) s = static_cast<int>(k);
    }
    if (s < 0) Fail(at, "marker '" + mk.name + "'.segment", "unknown segment '" + mk.segment + "'");
    for (size_t n = 0; n < m; ++n) {
      if (definition.markers[n].name == mk.name) Fail(at, "marker '" + mk.name + "'", "marker name used twice");
    }
    if (!mk.offset.allFinite()) Fail(at, "marker '" + mk.name + "'.offset", "non-finite offset");
    marker_segment.push_back(s);
  }
  return marker_segment;
}

}  // namespace

LegModel LegModel::FromDefinition(LegModelDefinition definition, const std::string& where) {
  const std::string at = Prefix(where);
  auto fail = [&](const std::string& field, const std::string& problem, const std::string& hint = "") {
    ThrowInputError(at + " (" + field + ")", problem, hint);
  };

  LegModel model;
  const auto& segs = definition.segments;
  if (segs.empty()) fail("segments", "the model has no segments");
  if (segs.size() > 64) fail("segments", "at most 64 segments (the PLY segment palette)");
  if (!segs[0].parent.empty()) {
    fail("segments[0].parent", "the first segment must be the root (the pelvis) with no parent");
  }
  model.segments_.resize(segs.size());
  std::array<bool, kNumJoints> seen{};
  int num_shape = 0;
  for (size_t k = 0; k < segs.size(); ++k) {
    const SegmentDefinition& s = segs[k];
    const std::string field = "segment '" + s.name + "'";
    if (s.name.empty()) fail("segments[" + std::to_string(k) + "].name", "empty segment name");
    for (size_t m = 0; m < k; ++m) {
      if (segs[m].name == s.name) fail(field, "segment name used twice");
    }
    SegmentData& d = model.segments_[k];
    if (k > 0) {
      if (s.parent.empty()) fail(field + ".parent", "only the first segment may be the root");
      d.parent = -1;
      for (size_t m = 0; m < k; ++m) {
        if (segs[m].name == s.parent) d.parent = static_cast<int>(m);
      }
      if (d.parent < 0) {
        fail(field + ".parent", "parent '" + s.parent + "' is not a segment listed before this one",
             "List every parent before its children");
      }
    }
    if (!s.origin_in_parent.allFinite() || !s.rotation_in_parent.allFinite()) {
      fail(field, "origin_in_parent and rotation_in_parent must be finite");
    }
    if (static_cast<int>(s.joints.size()) > kMaxJointsPerSegment) {
      fail(field + ".joints", "at most " + std::to_string(kMaxJointsPerSegment) + " joints per segment");
    }
    d.rotation_in_parent = ExpSO3(s.rotation_in_parent);
    d.origin_in_parent = s.origin_in_parent;
    d.num_joints = static_cast<int>(s.joints.size());
    for (int i = 0; i < d.num_joints; ++i) {
      const JointDefinition& j = s.joints[i];
      const std::string jfield = field + ".joints '" + j.name + "'";
      const int index = JointIndexFromName(j.name);
      if (index < 0) {
        fail(jfield, "unknown joint name",
             "Use one of " + Join(kJointNames, ", ", [](std::string_view n) { return std::string(n); }));
      }
      if (seen[index]) fail(jfield, "joint listed twice");
      seen[index] = true;
      const double norm = j.axis.norm();
      if (!(std::abs(norm - 1.0) < 1e-3)) fail(jfield + ".axis", "the axis must be a unit vector (norm 1 +- 1e-3)");
      if (!(j.limit.lower <= j.limit.upper) || !std::isfinite(j.limit.lower) || !std::isfinite(j.limit.upper)) {
        fail(jfield + ".limits", "limits must be finite with lower <= upper");
      }
      d.joints[i] = index;
      d.axes[i] = j.axis / norm;
      model.limits_[index] = j.limit;
      model.joint_segment_[index] = static_cast<int>(k);
    }
    if (k == 0 && d.num_joints > 0) fail(field + ".joints", "the root moves by the 6 root parameters, not by joints");
    if (s.scaling) {
      const SegmentScaling& sc = *s.scaling;
      if (!(std::abs(sc.length_axis.norm() - 1.0) < 1e-3)) {
        fail(field + ".scaling.length_axis", "must be a unit vector (norm 1 +- 1e-3)");
      }
      if (!(sc.length > 0.0) || !std::isfinite(sc.length)) fail(field + ".scaling.length", "must be positive");
      if (!(sc.girth > 0.0) || !std::isfinite(sc.girth)) fail(field + ".scaling.girth", "must be positive");
      d.shape_index = num_shape;
      d.length_axis = sc.length_axis.normalized();
      num_shape += 2;
      model.shape_names_.push_back(s.name + ".length");
      model.shape_names_.push_back(s.name + ".girth");
    }
    // Chain joints and path.
    if (d.parent >= 0) {
      const SegmentData& p = model.segments_[d.parent];
      d.num_chain_joints = p.num_chain_joints;
      d.chain_joints = p.chain_joints;
      d.path.push_back(static_cast<int>(k));
      d.path.insert(d.path.end(), p.path.begin(), p.path.end());
      d.pelvis_from_segment_zero =
          p.pelvis_from_segment_zero * Rigid3d(d.rotation_in_parent, d.origin_in_parent);
    }
    for (int i = 0; i < d.num_joints; ++i) d.chain_joints[d.num_chain_joints++] = d.joints[i];
  }
  for (int j = 0; j < kNumJoints; ++j) {
    if (!seen[j]) fail("joints", "joint '" + std::string(kJointNames[j]) + "' is missing", "Every model has all 12 joints");
  }
  model.reference_shape_.resize(num_shape);
  for (size_t k = 0; k < segs.size(); ++k) {
    const SegmentData& d = model.segments_[k];
    if (d.shape_index >= 0) {
      model.reference_shape_[d.shape_index] = segs[k].scaling->length;
      model.reference_shape_[d.shape_index + 1] = segs[k].scaling->girth;
    }
  }

  BindMesh(at, model, &definition.mesh, &model.vertices_in_segment_);
  model.vertex_segment_ = definition.mesh.vertex_segment;
  model.marker_segment_ = MarkerSegments(at, definition);
  if (!(definition.standing_height >= 0.0) || !std::isfinite(definition.standing_height)) {
    fail("standing_height", "must be zero or positive");
  }
  model.definition_ = std::move(definition);
  return model;
}

int LegModel::SegmentIndex(const std::string& name) const {
  for (int k = 0; k < num_segments(); ++k) {
    if (definition_.segments[k].name == name) return k;
  }
  return -1;
}

int LegModel::MarkerIndex(const std::string& name) const {
  for (int m = 0; m < num_markers(); ++m) {
    if (definition_.markers[m].name == name) return m;
  }
  return -1;
}

bool LegModel::WithinLimits(const JointAngles& angles) const {
  for (int j = 0; j < kNumJoints; ++j) {
    if (angles[j] < limits_[j].lower || angles[j] > limits_[j].upper) return false;
  }
  return true;
}

JointAngles LegModel::ClampToLimits(const JointAngles& angles) const {
  JointAngles out;
  for (int j = 0; j < kNumJoints; ++j) out[j] = std::clamp(angles[j], limits_[j].lower, limits_[j].upper);
  return out;
}

Vector6d LegModel::JointTwistZero(int joint) const {
  const SegmentData& d = segments_[joint_segment_[joint]];
  const SegmentData& p = segments_[d.parent];
  // The joint frame at the zero pose: parent zero frame, then R0 (earlier joints are at 0).
  const Eigen::Matrix3d pelvis_from_joint = p.pelvis_from_segment_zero.rotation * d.rotation_in_parent;
  const Eigen::Vector3d centre = p.pelvis_from_segment_zero * d.origin_in_parent;
  for (int i = 0; i < d.num_joints; ++i) {
    if (d.joints[i] == joint) return RevoluteTwist(pelvis_from_joint * d.axes[i], centre);
  }
  LEGTRACK_CHECK(false) << "joint " << joint << " not found on its segment";
  return Vector6d::Zero();
}

LegPose LegModel::StandingPose() const {
  LegPose pose;
  pose.world_from_pelvis.translation = Eigen::Vector3d(0.0, 0.0, definition_.standing_height);
  return pose;
}

LegPose MirrorPose(const LegPose& pose) {
  const Eigen::Matrix3d M = Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  LegPose out;
  out.world_from_pelvis.rotation = M * pose.world_from_pelvis.rotation * M;
  out.world_from_pelvis.translation = M * pose.world_from_pelvis.translation;
  out.angles.head<6>() = pose.angles.tail<6>();
  out.angles.tail<6>() = pose.angles.head<6>();
  return out;
}

}  // namespace legtrack
