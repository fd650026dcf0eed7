// Forward kinematics of the leg model and its analytic Jacobians (paper eq. 3), Pinocchio-style:
// an immutable LegModel and a per-thread LegState that UpdateKinematics fills once per pose; the
// point and Jacobian functions then only read the cached transforms and joint twists.
//
//   LegState state(model);                       // allocates, once
//   UpdateKinematics(model, pose, &state);       // per pose: segment transforms, joint twists
//   LinearizeVertices(model, state, ids, RootJacobian::kWorldTwist, points, jacobians);
//
// Pose parameters are ordered as core/joints.h's PoseParameters: 6 root columns, then the 12 joints
// in kJointNames order. The root columns depend on RootJacobian:
// - kWorldTwist: d/d(omega, v) of the left perturbation world_from_pelvis <- exp(xi^) world_from_pelvis,
//   xi a twist in world coordinates: the paper's fixed-point linearisation exp(theta xi^) ~ I + theta xi^
//   applied to the posed chain. Column order (omega_x, omega_y, omega_z, v_x, v_y, v_z), as core's
//   twists. A solver step (dxi, dtheta) updates world_from_pelvis = ExpSE3(dxi) * world_from_pelvis
//   and angles += dtheta.
// - kStoredParameters: d/d(pelvis_tx, pelvis_ty, pelvis_tz, pelvis_rx, pelvis_ry, pelvis_rz), the
//   root as stored in files (translation in metres, rotation vector in radians, via the left Jacobian
//   of SO(3)).
// Joint column j of a point p on a segment below joint j is omega_j x p + v_j, with (omega_j, v_j)
// the joint's current twist in world coordinates (zero for joints not above the point's segment).
//
// Points inside a triangle: every triangle lies on one segment and posing is affine per segment, so
// the barycentric combination of its vertices' points and Jacobians is exact.
//
// No function here allocates after LegState's construction (PoseMeshInto: after its first call for a mesh). Units:
// metres, radians.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "core/joints.h"
#include "core/rigid.h"
#include "core/tri_mesh.h"
#include "model/leg_model.h"

namespace legtrack {

enum class RootJacobian {
  kWorldTwist,        // left world-frame twist (omega, v): the solver's linearisation
  kStoredParameters,  // pelvis_tx..tz, pelvis_rx..rz
};
std::string RootJacobianToString(RootJacobian value);
// InputError naming `where`, the value and the accepted names for an unknown string.
RootJacobian StringToRootJacobian(const std::string& value, const std::string& where = "");

// d(point_in_world) / d(pose parameters): 3 x 18.
using PointPoseJacobian = Eigen::Matrix<double, 3, kNumPoseParameters>;

// Per-pose workspace. Sized for one model at construction; reusable for any number of poses of
// that model. Not shared between threads (one per thread; the model may be shared).
class LegState {
 public:
  explicit LegState(const LegModel& model);

  // world_from_<segment> at the last UpdateKinematics.
  const Rigid3d& world_from_segment(int segment) const { return world_from_segment_[segment]; }
  // Current world twist (omega, v) of a joint (JointIndex): the axis direction and v = c x omega.
  const Vector6d& joint_twist_in_world(int joint) const { return joint_twist_[joint]; }
  // Current joint centre (the point all of a segment's axes pass through), world frame.
  const Eigen::Vector3d& joint_centre_in_world(int segment) const { return centre_[segment]; }
  // The pose and shape of the last UpdateKinematics.
  const PoseParameters& pose_parameters() const { return parameters_; }
  const Eigen::VectorXd& shape() const { return shape_; }
  // Posed vertices (world frame), filled by PoseVertices(); one per model vertex.
  const std::vector<Eigen::Vector3d>& vertices_in_world() const { return vertices_in_world_; }

  bool updated() const { return updated_; }

 private:
  friend void UpdateKinematics(const LegModel&, const PoseParameters&, const Eigen::VectorXd&, LegState*);
  friend void PoseVertices(const LegModel&, LegState*);
  friend struct KinematicsAccess;

  int num_segments_ = 0;
  int num_vertices_ = 0;
  bool updated_ = false;
  PoseParameters parameters_ = PoseParameters::Zero();
  Eigen::VectorXd shape_;
  Eigen::Vector3d root_translation_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d root_left_jacobian_ = Eigen::Matrix3d::Identity();  // LeftJacobianSO3(pelvis_r)
  std::vector<Rigid3d> world_from_segment_;
  // Posing matrix per segment: rotation * S (S = shape scaling in the segment frame).
  std::vector<Eigen::Matrix3d> world_from_segment_scaled_;
  // Shape derivatives: per segment, of its own scaling (world rotation * dS/dL, * dS/dG), and of its
  // origin's world position w.r.t. its parent's length and girth (a translation of the subtree).
  std::vector<Eigen::Matrix3d> dscaled_dlength_;
  std::vector<Eigen::Matrix3d> dscaled_dgirth_;
  std::vector<Eigen::Vector3d> dorigin_dparent_length_;
  std::vector<Eigen::Vector3d> dorigin_dparent_girth_;
  std::vector<Eigen::Vector3d> centre_;
  std::array<Vector6d, kNumJoints> joint_twist_{};
  std::vector<Eigen::Vector3d> vertices_in_world_;
};

// Computes every segment transform and joint twist for a pose and shape (shape: size
// model.num_shape_parameters(), metres; see leg_model.h). The parameter overload keeps the stored
// rotation vector exactly (its Jacobian columns use it); the LegPose overloads take LogSO3 of the
// rotation. Without `shape`: the model's reference shape.
void UpdateKinematics(const LegModel& model, const PoseParameters& pose, const Eigen::VectorXd& shape,
                      LegState* state);
void UpdateKinematics(const LegModel& model, const PoseParameters& pose, LegState* state);
void UpdateKinematics(const LegModel& model, const LegPose& pose, LegState* state);
void UpdateKinematics(const LegModel& model, const LegPose& pose, const Eigen::VectorXd& shape,
                      LegState* state);

// Posed position of all vertices into state->vertices_in_world() (world frame, m).
void PoseVertices(const LegModel& model, LegState* state);
// The same into the caller's buffer (one entry per model vertex).
void PoseVertices(const LegModel& model, const LegState& state, std::span<Eigen::Vector3d> vertices_in_world);
// The posed surface mesh into *mesh (world frame, m): the posed vertices and the model's triangles,
// with their segments, ready for the rasteriser. Reuse one mesh per thread: after the first call for
// a model nothing is allocated and the triangles are not copied again (only compared).
void PoseMeshInto(const LegModel& model, const LegState& state, TriMesh* mesh);

// A point given in a segment's frame at the reference shape, posed into the world (m).
Eigen::Vector3d SegmentPointInWorld(const LegModel& model, const LegState& state, int segment,
                                    const Eigen::Vector3d& point_in_segment);
Eigen::Vector3d VertexInWorld(const LegModel& model, const LegState& state, int vertex);
Eigen::Vector3d MarkerInWorld(const LegModel& model, const LegState& state, int marker);

// Posed point and its 3 x 18 Jacobian for a point on a segment (frame and shape as above).
void LinearizeSegmentPoint(const LegModel& model, const LegState& state, int segment,
                           const Eigen::Vector3d& point_in_segment, RootJacobian root,
                           Eigen::Vector3d* point_in_world, PointPoseJacobian* J_point_pose);

// The fixed-point scheme's linearisation for a set of vertices: for each vertex_ids[i], its posed
// point (world, m) and 3 x 18 Jacobian, written into the caller's buffers (same length as
// vertex_ids; either output span may be empty to skip it).
void LinearizeVertices(const LegModel& model, const LegState& state, std::span<const int> vertex_ids,
                       RootJacobian root, std::span<Eigen::Vector3d> points_in_world,
                       std::span<PointPoseJacobian> J_point_pose);
// The same for markers (marker indices).
void LinearizeMarkers(const LegModel& model, const LegState& state, std::span<const int> marker_ids,
                      RootJacobian root, std::span<Eigen::Vector3d> points_in_world,
                      std::span<PointPoseJacobian> J_point_pose);

// Jacobians w.r.t. the shape parameters (3 x model.num_shape_parameters() per point, m/m), at the
// state's pose and shape. Output: a (3 * ids.size()) x num_shape_parameters matrix, rows 3i..3i+2
// for ids[i]; it must have that size (no resizing, no allocation).
void ShapeJacobianSegmentPoint(const LegModel& model, const LegState& state, int segment,
                               const Eigen::Vector3d& point_in_segment,
                               Eigen::Ref<Eigen::MatrixXd> J_point_shape);
void ShapeJacobianVertices(const LegModel& model, const LegState& state, std::span<const int> vertex_ids,
                           Eigen::Ref<Eigen::MatrixXd> J_points_shape);
void ShapeJacobianMarkers(const LegModel& model, const LegState& state, std::span<const int> marker_ids,
                          Eigen::Ref<Eigen::MatrixXd> J_points_shape);

}  // namespace legtrack
