// Rigid transforms and twists: SO(3)/SE(3) exp and log via Rodrigues, adjoints, left Jacobians.
//
// Conventions (docs/ARCHITECTURE.md):
// - A Rigid3d maps points from a source frame into a target frame and is named target_from_source:
//   point_in_cam = cam_from_world * point_in_world, i.e. X_cam = R X_world + t (OpenCV).
// - A twist is a 6-vector xi = (omega, v) with the rotational part first, as in the paper's eq. (2)
//   (xi = (omega_1, omega_2, omega_3, v)); its hat is [[omega^, v], [0, 0]] and exp(xi^) a rigid motion.
//   The "theta" of the paper is folded into the twist (exp(theta xi^) = ExpSE3(theta * xi)).
// - A revolute joint with unit axis `axis` through point `point` has the zero-pitch twist
//   (axis, -axis x point) (Murray, Li, Sastry 1994, ch. 2); RevoluteTwist builds it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace legtrack {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Skew-symmetric matrix with Hat(a) * b == a.cross(b).
Eigen::Matrix3d Hat(const Eigen::Vector3d& a);

// Rodrigues' formula. Exact near zero (Taylor series below 1e-8 rad is not needed: we use the
// series for the coefficients themselves).
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& rotation_vector);
// Inverse of ExpSO3 with |result| in [0, pi]. Accurate at 0 and near pi.
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& rotation);
// Left Jacobian of SO(3): ExpSO3(r + dr) = ExpSO3(LeftJacobianSO3(r) * dr) * ExpSO3(r) + O(dr^2).
Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& rotation_vector);
// Inverse of the left Jacobian.
Eigen::Matrix3d LeftJacobianInverseSO3(const Eigen::Vector3d& rotation_vector);

// A rigid transform target_from_source: x_target = rotation * x_source + translation.
struct Rigid3d {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}

  static Rigid3d Identity() { return Rigid3d(); }
  // From a rotation vector (radians) and a translation.
  static Rigid3d FromRotationVector(const Eigen::Vector3d& rotation_vector,
                                    const Eigen::Vector3d& translation);

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  // Composition: (a_from_b * b_from_c) is a_from_c.
  Rigid3d operator*(const Rigid3d& other) const {
    return Rigid3d(rotation * other.rotation, rotation * other.translation + translation);
  }
  Rigid3d Inverse() const {
    const Eigen::Matrix3d rt = rotation.transpose();
    return Rigid3d(rt, -(rt * translation));
  }
  Eigen::Matrix4d ToMatrix() const;
  Eigen::Vector3d RotationVector() const { return LogSO3(rotation); }
};

// exp of the twist hat: a rigid motion. Rodrigues for the rotation, V(omega) for the translation.
Rigid3d ExpSE3(const Vector6d& twist);
// Inverse of ExpSE3 (rotation part in [0, pi]).
Vector6d LogSE3(const Rigid3d& transform);

// Adjoint of a transform acting on twists (omega, v): Ad(T) xi = (T xi^ T^-1)^vee.
// With T = [R t]: Ad = [[R, 0], [t^ R, R]].
Matrix6d Adjoint(const Rigid3d& transform);

// Zero-pitch twist of a revolute joint: unit `axis` through `point`, both in the same frame.
Vector6d RevoluteTwist(const Eigen::Vector3d& axis, const Eigen::Vector3d& point);

// Velocity of a point under a twist: d/dt exp(t xi^) p at t = 0, i.e. omega x p + v.
inline Eigen::Vector3d TwistVelocity(const Vector6d& twist, const Eigen::Vector3d& point) {
  return twist.head<3>().cross(point) + twist.tail<3>();
}

// d(point)/d(twist) at zero twist for a left perturbation exp(xi^) * point: [-point^, I] (3x6).
Eigen::Matrix<double, 3, 6> PointJacobianLeftTwist(const Eigen::Vector3d& point);

// The rotation nearest (Frobenius norm) to `m`, with determinant +1 (SVD).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// How well the point pairs of a FitRigidTransform determine the transform (STYLE.md: a Summary for
// a numerical outcome; the fit itself never throws).
struct RigidFitSummary {
  // A singular value of the cross-covariance counts towards `rank` when it exceeds this fraction of
  // the largest (the rounding level of the centred coordinates' squares, not a measurement tolerance).
  static constexpr double kRankTolerance = 1e-6;

  // Pairs finite in both lists: the fit uses these (at least 3 for a transform).
  int num_pairs = 0;
  // Singular values of the cross-covariance H = sum_i (reference_i - mean)(measured_i - mean)^T,
  // descending, in the points' unit squared (zero with fewer than 1 pair).
  Eigen::Vector3d singular_values = Eigen::Vector3d::Zero();
  // Singular values above kRankTolerance times the largest: 0 when the points of either list coincide,
  // 1 when they lie on a line, 2 on a plane, 3 otherwise (the smaller of the two lists' ranks).
  int rank = 0;

  // The rotation is unique: at least 3 pairs and rank >= 2. With rank 1 any rotation about the
  // points' line fits as well (the returned one is an arbitrary choice of the SVD), with rank 0 any
  // rotation does.
  bool IsSolutionUsable() const { return num_pairs >= 3 && rank >= 2; }
  // Second over largest singular value, in [0, 1] (0 without pairs): near 0 the points are nearly
  // collinear and the rotation about their line is poorly determined by noise.
  double Conditioning() const;
  // "N point pairs, rank R (singular values a, b, c)".
  std::string BriefReport() const;
};

// The rigid transform (R, t) mapping the reference positions `reference` onto `measured` (Kabsch,
// least squares, proper rotation: measured_i ~ R reference_i + t) over the entries valid in both
// (finite); false when fewer than 3, leaving `rotation` and `translation` untouched. `summary`
// (optional) receives the pair count and the degeneracy (rank) whether or not the fit succeeds:
// true with !summary->IsSolutionUsable() means collinear or coincident points, whose rotation is
// not determined.
bool FitRigidTransform(const std::vector<Eigen::Vector3d>& reference, const std::vector<Eigen::Vector3d>& measured,
                       Eigen::Matrix3d* rotation, Eigen::Vector3d* translation, RigidFitSummary* summary = nullptr);

}  // namespace legtrack
