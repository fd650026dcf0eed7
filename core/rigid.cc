#include "core/rigid.h"

#include <cmath>
#include <cstdio>

#include <Eigen/SVD>

namespace legtrack {
namespace {

// Coefficients of Rodrigues' formula and its relatives, with series near zero:
//   a = sin(t)/t, b = (1 - cos t)/t^2, c = (t - sin t)/t^3.
struct RodriguesCoefficients {
  double a, b, c;
};

RodriguesCoefficients Coefficients(double theta) {
  const double t2 = theta * theta;
  if (theta < 1e-4) {
    return {1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0};
  }
  const double s = std::sin(theta), co = std::cos(theta);
  return {s / theta, (1.0 - co) / t2, (theta - s) / (t2 * theta)};
}

}  // namespace

Eigen::Matrix3d Hat(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return m;
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w) {
  const auto k = Coefficients(w.norm());
  const Eigen::Matrix3d W = Hat(w);
  return Eigen::Matrix3d::Identity() + k.a * W + k.b * W * W;
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  // Eigen's AngleAxis handles the angle near pi robustly (it goes through a quaternion).
  const Eigen::Quaterniond q(R);
  Eigen::Quaterniond qn = q.normalized();
  if (qn.w() < 0.0) qn.coeffs() = -qn.coeffs();
  const Eigen::Vector3d v = qn.vec();
  const double sin_half = v.norm();
  if (sin_half < 1e-12) {
    // theta ~ 2 sin_half; log = 2 v / w to first order.
    return 2.0 * v / qn.w();
  }
  const double theta = 2.0 * std::atan2(sin_half, qn.w());
  return v * (theta / sin_half);
}

Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& w) {
  const auto k = Coefficients(w.norm());
  const Eigen::Matrix3d W = Hat(w);
  return Eigen::Matrix3d::Identity() + k.b * W + k.c * W * W;
}

Eigen::Matrix3d LeftJacobianInverseSO3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = Hat(w);
  double d;  // (1/t^2) (1 - (t/2) cot(t/2)) ~ 1/12 + t^2/720
  if (theta < 1e-4) {
    d = 1.0 / 12.0 + theta * theta / 720.0;
  } else {
    const double half = 0.5 * theta;
    d = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
  }
  return Eigen::Matrix3d::Identity() - 0.5 * W + d * W * W;
}

Rigid3d Rigid3d::FromRotationVector(const Eigen::Vector3d& rotation_vector,
                                    const Eigen::Vector3d& translation) {
  return Rigid3d(ExpSO3(rotation_vector), translation);
}

Eigen::Matrix4d Rigid3d::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Rigid3d ExpSE3(const Vector6d& twist) {
  const Eigen::Vector3d w = twist.head<3>();
  const Eigen::Vector3d v = twist.tail<3>();
  return Rigid3d(ExpSO3(w), LeftJacobianSO3(w) * v);
}

Vector6d LogSE3(const Rigid3d& transform) {
  Vector6d xi;
  const Eigen::Vector3d w = LogSO3(transform.rotation);
  xi.head<3>() = w;
  xi.tail<3>() = LeftJacobianInverseSO3(w) * transform.translation;
  return xi;
}

Matrix6d Adjoint(const Rigid3d& T) {
  Matrix6d ad = Matrix6d::Zero();
  ad.topLeftCorner<3, 3>() = T.rotation;
  ad.bottomRightCorner<3, 3>() = T.rotation;
  ad.bottomLeftCorner<3, 3>() = Hat(T.translation) * T.rotation;
  return ad;
}

Vector6d RevoluteTwist(const Eigen::Vector3d& axis, const Eigen::Vector3d& point) {
  Vector6d xi;
  const Eigen::Vector3d a = axis.normalized();
  xi.head<3>() = a;
  xi.tail<3>() = -a.cross(point);
  return xi;
}

Eigen::Matrix<double, 3, 6> PointJacobianLeftTwist(const Eigen::Vector3d& point) {
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>() = -Hat(point);
  J.rightCols<3>().setIdentity();
  return J;
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() > 0 ? 1 : -1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

double RigidFitSummary::Conditioning() const {
  return singular_values(0) > 0 ? singular_values(1) / singular_values(0) : 0.0;
}

std::string RigidFitSummary::BriefReport() const {
  char b[160];
  std::snprintf(b, sizeof(b), "%d point pairs, rank %d (singular values %.3g, %.3g, %.3g)", num_pairs, rank,
                singular_values(0), singular_values(1), singular_values(2));
  return b;
}

bool FitRigidTransform(const std::vector<Eigen::Vector3d>& reference, const std::vector<Eigen::Vector3d>& measured,
                       Eigen::Matrix3d* rotation, Eigen::Vector3d* translation, RigidFitSummary* summary) {
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t i = 0; i < reference.size() && i < measured.size(); ++i) {
    if (!reference[i].allFinite() || !measured[i].allFinite()) continue;
    ca += reference[i];
    cb += measured[i];
    ++n;
  }
  if (summary != nullptr) *summary = RigidFitSummary{};
  if (n == 0) return false;
  ca /= n;
  cb /= n;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < reference.size() && i < measured.size(); ++i) {
    if (!reference[i].allFinite() || !measured[i].allFinite()) continue;
    H += (reference[i] - ca) * (measured[i] - cb).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (summary != nullptr) {
    summary->num_pairs = n;
    summary->singular_values = svd.singularValues();
    const double largest = summary->singular_values(0);
    for (int k = 0; k < 3; ++k) {
      if (largest > 0 && summary->singular_values(k) > RigidFitSummary::kRankTolerance * largest) ++summary->rank;
    }
  }
  if (n < 3) return false;
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  *rotation = svd.matrixV() * D * svd.matrixU().transpose();
  *translation = cb - *rotation * ca;
  return true;
}

}  // namespace legtrack
