#include "model/kinematics.h"

#include "core/error.h"
#include "core/enum_names.h"

namespace legtrack {

namespace {

constexpr EnumName<RootJacobian> kRootJacobianNames[] = {
    {RootJacobian::kWorldTwist, "world_twist"},
    {RootJacobian::kStoredParameters, "stored_parameters"},
};

}  // namespace

std::string RootJacobianToString(RootJacobian value) { return EnumToName(kRootJacobianNames, value); }

RootJacobian StringToRootJacobian(const std::string& value, const std::string& where) {
  return EnumFromName(kRootJacobianNames, value, where, "root jacobian");
}

// Read access to LegState's cache for the free functions of this file.
struct KinematicsAccess {
  static const Eigen::Matrix3d& Scaled(const LegState& s, int k) { return s.world_from_segment_scaled_[k]; }
  static const Eigen::Vector3d& RootTranslation(const LegState& s) { return s.root_translation_; }
  static const Eigen::Matrix3d& RootLeftJacobian(const LegState& s) { return s.root_left_jacobian_; }
  static const Eigen::Matrix3d& DScaledDLength(const LegState& s, int k) { return s.dscaled_dlength_[k]; }
  static const Eigen::Matrix3d& DScaledDGirth(const LegState& s, int k) { return s.dscaled_dgirth_[k]; }
  static const Eigen::Vector3d& DOriginDParentLength(const LegState& s, int k) { return s.dorigin_dparent_length_[k]; }
  static const Eigen::Vector3d& DOriginDParentGirth(const LegState& s, int k) { return s.dorigin_dparent_girth_[k]; }
};

namespace {

using A = KinematicsAccess;

void CheckState(const LegModel& model, const LegState& state) {
  LEGTRACK_CHECK(state.updated()) << "UpdateKinematics must run before posing points";
  LEGTRACK_CHECK(static_cast<int>(state.vertices_in_world().size()) == model.num_vertices())
      << "LegState was built for another model";
}

inline Eigen::Vector3d PosePoint(const LegState& state, int segment, const Eigen::Vector3d& p) {
  return A::Scaled(state, segment) * p + state.world_from_segment(segment).translation;
}

// Writes point and Jacobian for point p (segment frame, reference shape) on `segment`.
inline void Linearize(const LegModel& model, const LegState& state, int segment, const Eigen::Vector3d& p0,
                      RootJacobian root, Eigen::Vector3d* point, PointPoseJacobian* J) {
  const Eigen::Vector3d p = PosePoint(state, segment, p0);
  if (point) *point = p;
  if (!J) return;
  J->setZero();
  if (root == RootJacobian::kWorldTwist) {
    // d(exp(xi^) p)/d(omega, v) at xi = 0: [-p^, I].
    J->block<3, 3>(0, 0) = -Hat(p);
    J->block<3, 3>(0, 3).setIdentity();
  } else {
    // p = R(r) q + t with R(r + dr) ~ Exp(Jl(r) dr) R(r): dp/dr = -(p - t)^ Jl(r).
    J->block<3, 3>(0, 0).setIdentity();
    J->block<3, 3>(0, 3) = -Hat(p - A::RootTranslation(state)) * A::RootLeftJacobian(state);
  }
  const LegModel::SegmentData& d = model.segment_data(segment);
  for (int c = 0; c < d.num_chain_joints; ++c) {
    const int j = d.chain_joints[c];
    const Vector6d& xi = state.joint_twist_in_world(j);
    J->col(kNumRootParameters + j) = xi.head<3>().cross(p) + xi.tail<3>();
  }
}

template <typename Row>
void ShapeColumns(const LegModel& model, const LegState& state, int segment, const Eigen::Vector3d& p0,
                  Row&& J) {
  J.setZero();
  const LegModel::SegmentData& d = model.segment_data(segment);
  if (d.shape_index >= 0) {
    J.col(d.shape_index) = A::DScaledDLength(state, segment) * p0;
    J.col(d.shape_index + 1) = A::DScaledDGirth(state, segment) * p0;
  }
  for (int m : d.path) {
    const int ps = model.segment_data(model.segment_parent(m)).shape_index;
    if (ps >= 0) {
      J.col(ps) += A::DOriginDParentLength(state, m);
      J.col(ps + 1) += A::DOriginDParentGirth(state, m);
    }
  }
}

}  // namespace

LegState::LegState(const LegModel& model)
    : num_segments_(model.num_segments()),
      num_vertices_(model.num_vertices()),
      shape_(model.reference_shape()),
      world_from_segment_(model.num_segments()),
      world_from_segment_scaled_(model.num_segments(), Eigen::Matrix3d::Identity()),
      dscaled_dlength_(model.num_segments(), Eigen::Matrix3d::Zero()),
      dscaled_dgirth_(model.num_segments(), Eigen::Matrix3d::Zero()),
      dorigin_dparent_length_(model.num_segments(), Eigen::Vector3d::Zero()),
      dorigin_dparent_girth_(model.num_segments(), Eigen::Vector3d::Zero()),
      centre_(model.num_segments(), Eigen::Vector3d::Zero()),
      vertices_in_world_(model.num_vertices(), Eigen::Vector3d::Zero()) {
  for (auto& xi : joint_twist_) xi.setZero();
}

void UpdateKinematics(const LegModel& model, const PoseParameters& pose, const Eigen::VectorXd& shape,
                      LegState* state) {
  LEGTRACK_CHECK(state != nullptr);
  LEGTRACK_CHECK(state->num_segments_ == model.num_segments() && state->num_vertices_ == model.num_vertices())
      << "LegState was built for another model";
  LEGTRACK_CHECK(shape.size() == model.num_shape_parameters())
      << "shape has " << shape.size() << " entries, the model " << model.num_shape_parameters();
  LegState& s = *state;
  s.parameters_ = pose;
  s.shape_ = shape;  // same size: no allocation
  const Eigen::Vector3d r = pose.segment<3>(3);
  s.root_translation_ = pose.head<3>();
  s.root_left_jacobian_ = LeftJacobianSO3(r);
  s.world_from_segment_[0] = Rigid3d(ExpSO3(r), s.root_translation_);
  s.centre_[0] = s.root_translation_;

  // Scaling matrices S_k (segment frame), kept in dscaled_* until the rotation is known.
  const Eigen::VectorXd& ref = model.reference_shape();
  auto scaling = [&](int k, Eigen::Matrix3d* S, Eigen::Matrix3d* dS_dL, Eigen::Matrix3d* dS_dG) {
    const LegModel::SegmentData& d = model.segment_data(k);
    if (d.shape_index < 0) {
      S->setIdentity();
      dS_dL->setZero();
      dS_dG->setZero();
      return;
    }
    const double length_ref = ref[d.shape_index], girth_ref = ref[d.shape_index + 1];
    const double lambda = shape[d.shape_index] / length_ref, gamma = shape[d.shape_index + 1] / girth_ref;
    const Eigen::Matrix3d aat = d.length_axis * d.length_axis.transpose();
    *S = gamma * Eigen::Matrix3d::Identity() + (lambda - gamma) * aat;
    *dS_dL = aat / length_ref;
    *dS_dG = (Eigen::Matrix3d::Identity() - aat) / girth_ref;
  };

  const int n = model.num_segments();
  for (int k = 0; k < n; ++k) {
    const LegModel::SegmentData& d = model.segment_data(k);
    if (k > 0) {
      const int p = d.parent;
      const Rigid3d& world_from_parent = s.world_from_segment_[p];
      Eigen::Matrix3d S_p, dS_dL_p, dS_dG_p;
      scaling(p, &S_p, &dS_dL_p, &dS_dG_p);
      const Eigen::Vector3d origin = world_from_parent * (S_p * d.origin_in_parent);
      s.centre_[k] = origin;
      s.dorigin_dparent_length_[k] = world_from_parent.rotation * (dS_dL_p * d.origin_in_parent);
      s.dorigin_dparent_girth_[k] = world_from_parent.rotation * (dS_dG_p * d.origin_in_parent);
      Eigen::Matrix3d R = world_from_parent.rotation * d.rotation_in_parent;
      for (int i = 0; i < d.num_joints; ++i) {
        const int j = d.joints[i];
        const Eigen::Vector3d omega = R * d.axes[i];
        s.joint_twist_[j].head<3>() = omega;
        s.joint_twist_[j].tail<3>() = origin.cross(omega);  // v = -omega x c
        R = R * ExpSO3(pose[kNumRootParameters + j] * d.axes[i]);
      }
      s.world_from_segment_[k] = Rigid3d(R, origin);
    }
    Eigen::Matrix3d S, dS_dL, dS_dG;
    scaling(k, &S, &dS_dL, &dS_dG);
    const Eigen::Matrix3d& R = s.world_from_segment_[k].rotation;
    s.world_from_segment_scaled_[k] = R * S;
    s.dscaled_dlength_[k] = R * dS_dL;
    s.dscaled_dgirth_[k] = R * dS_dG;
  }
  s.updated_ = true;
}

void UpdateKinematics(const LegModel& model, const PoseParameters& pose, LegState* state) {
  UpdateKinematics(model, pose, model.reference_shape(), state);
}

void UpdateKinematics(const LegModel& model, const LegPose& pose, LegState* state) {
  UpdateKinematics(model, pose.ToParameters(), model.reference_shape(), state);
}

void UpdateKinematics(const LegModel& model, const LegPose& pose, const Eigen::VectorXd& shape,
                      LegState* state) {
  UpdateKinematics(model, pose.ToParameters(), shape, state);
}

void PoseVertices(const LegModel& model, const LegState& state, std::span<Eigen::Vector3d> vertices_in_world) {
  CheckState(model, state);
  LEGTRACK_CHECK(static_cast<int>(vertices_in_world.size()) == model.num_vertices())
      << vertices_in_world.size() << " posed vertices for a model of " << model.num_vertices();
  const auto& seg = model.vertex_segment();
  const auto& p0 = model.vertices_in_segment();
  for (int i = 0; i < model.num_vertices(); ++i) vertices_in_world[i] = PosePoint(state, seg[i], p0[i]);
}

void PoseVertices(const LegModel& model, LegState* state) { PoseVertices(model, *state, state->vertices_in_world_); }

void PoseMeshInto(const LegModel& model, const LegState& state, TriMesh* mesh) {
  const std::vector<MeshTriangle>& triangles = model.triangles();
  if (mesh->triangles != triangles) mesh->triangles.assign(triangles.begin(), triangles.end());
  mesh->vertices.resize(model.num_vertices());
  PoseVertices(model, state, mesh->vertices);
}

Eigen::Vector3d SegmentPointInWorld(const LegModel& model, const LegState& state, int segment,
                                    const Eigen::Vector3d& point_in_segment) {
  CheckState(model, state);
  return PosePoint(state, segment, point_in_segment);
}

Eigen::Vector3d VertexInWorld(const LegModel& model, const LegState& state, int vertex) {
  CheckState(model, state);
  return PosePoint(state, model.vertex_segment()[vertex], model.vertices_in_segment()[vertex]);
}

Eigen::Vector3d MarkerInWorld(const LegModel& model, const LegState& state, int marker) {
  CheckState(model, state);
  return PosePoint(state, model.marker_segment(marker), model.marker(marker).offset);
}

void LinearizeSegmentPoint(const LegModel& model, const LegState& state, int segment,
                           const Eigen::Vector3d& point_in_segment, RootJacobian root,
                           Eigen::Vector3d* point_in_world, PointPoseJacobian* J_point_pose) {
  CheckState(model, state);
  Linearize(model, state, segment, point_in_segment, root, point_in_world, J_point_pose);
}

void LinearizeVertices(const LegModel& model, const LegState& state, std::span<const int> vertex_ids,
                       RootJacobian root, std::span<Eigen::Vector3d> points_in_world,
                       std::span<PointPoseJacobian> J_point_pose) {
  CheckState(model, state);
  LEGTRACK_CHECK(points_in_world.empty() || points_in_world.size() == vertex_ids.size());
  LEGTRACK_CHECK(J_point_pose.empty() || J_point_pose.size() == vertex_ids.size());
  const auto& seg = model.vertex_segment();
  const auto& p0 = model.vertices_in_segment();
  for (size_t i = 0; i < vertex_ids.size(); ++i) {
    const int v = vertex_ids[i];
    Linearize(model, state, seg[v], p0[v], root, points_in_world.empty() ? nullptr : &points_in_world[i],
              J_point_pose.empty() ? nullptr : &J_point_pose[i]);
  }
}

void LinearizeMarkers(const LegModel& model, const LegState& state, std::span<const int> marker_ids,
                      RootJacobian root, std::span<Eigen::Vector3d> points_in_world,
                      std::span<PointPoseJacobian> J_point_pose) {
  CheckState(model, state);
  LEGTRACK_CHECK(points_in_world.empty() || points_in_world.size() == marker_ids.size());
  LEGTRACK_CHECK(J_point_pose.empty() || J_point_pose.size() == marker_ids.size());
  for (size_t i = 0; i < marker_ids.size(); ++i) {
    const int m = marker_ids[i];
    Linearize(model, state, model.marker_segment(m), model.marker(m).offset, root,
              points_in_world.empty() ? nullptr : &points_in_world[i],
              J_point_pose.empty() ? nullptr : &J_point_pose[i]);
  }
}

void ShapeJacobianSegmentPoint(const LegModel& model, const LegState& state, int segment,
                               const Eigen::Vector3d& point_in_segment,
                               Eigen::Ref<Eigen::MatrixXd> J_point_shape) {
  CheckState(model, state);
  LEGTRACK_CHECK(J_point_shape.rows() == 3 && J_point_shape.cols() == model.num_shape_parameters());
  ShapeColumns(model, state, segment, point_in_segment, J_point_shape);
}

void ShapeJacobianVertices(const LegModel& model, const LegState& state, std::span<const int> vertex_ids,
                           Eigen::Ref<Eigen::MatrixXd> J_points_shape) {
  CheckState(model, state);
  LEGTRACK_CHECK(J_points_shape.rows() == 3 * static_cast<Eigen::Index>(vertex_ids.size()) &&
                 J_points_shape.cols() == model.num_shape_parameters());
  for (size_t i = 0; i < vertex_ids.size(); ++i) {
    const int v = vertex_ids[i];
    ShapeColumns(model, state, model.vertex_segment()[v], model.vertices_in_segment()[v],
                 J_points_shape.middleRows<3>(3 * i));
  }
}

void ShapeJacobianMarkers(const LegModel& model, const LegState& state, std::span<const int> marker_ids,
                          Eigen::Ref<Eigen::MatrixXd> J_points_shape) {
  CheckState(model, state);
  LEGTRACK_CHECK(J_points_shape.rows() == 3 * static_cast<Eigen::Index>(marker_ids.size()) &&
                 J_points_shape.cols() == model.num_shape_parameters());
  for (size_t i = 0; i < marker_ids.size(); ++i) {
    const int m = marker_ids[i];
    ShapeColumns(model, state, model.marker_segment(m), model.marker(m).offset,
                 J_points_shape.middleRows<3>(3 * i));
  }
}

}  // namespace legtrack
