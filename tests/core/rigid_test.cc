#include "core/rigid.h"

#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "tests/jacobian_check.h"

namespace legtrack {
namespace {

using ::legtrack::test::ExpectJacobianNear;
using ::legtrack::test::NumericJacobian;

Eigen::Vector3d RandomVector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return Eigen::Vector3d(u(rng), u(rng), u(rng));
}

TEST(Rigid, ExpLogSO3RoundTripsIncludingNearZeroAndNearPi) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d w = RandomVector(rng, 1.8);
    if (i % 4 == 1) w *= 1e-9;
    if (i % 4 == 2) w = w.normalized() * (M_PI - 1e-7);
    const Eigen::Vector3d back = LogSO3(ExpSO3(w));
    EXPECT_LT((back - w).norm(), 1e-9) << "w = " << w.transpose();
    const Eigen::Matrix3d R = ExpSO3(w);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
}

TEST(Rigid, ExpSO3MatchesEigenAngleAxis) {
  std::mt19937 rng(2);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d w = RandomVector(rng, 3.0);
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_LT((ExpSO3(w) - expected).norm(), 1e-12);
  }
}

TEST(Rigid, ExpLogSE3RoundTrips) {
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    Vector6d xi;
    xi << RandomVector(rng, 1.7), RandomVector(rng, 3.0);  // |omega| < pi
    if (i % 3 == 1) xi.head<3>() *= 1e-10;
    const Vector6d back = LogSE3(ExpSE3(xi));
    EXPECT_LT((back - xi).norm(), 1e-9);
  }
}

TEST(Rigid, ExpSE3MatchesMatrixExponentialOfTheTwistHat) {
  // exp of the 4x4 hat by a truncated power series with scaling and squaring.
  std::mt19937 rng(4);
  for (int i = 0; i < 20; ++i) {
    Vector6d xi;
    xi << RandomVector(rng, 2.0), RandomVector(rng, 1.0);
    Eigen::Matrix4d hat = Eigen::Matrix4d::Zero();
    hat.topLeftCorner<3, 3>() = Hat(xi.head<3>());
    hat.topRightCorner<3, 1>() = xi.tail<3>();
    const int squarings = 10;
    const Eigen::Matrix4d a = hat / std::pow(2.0, squarings);
    Eigen::Matrix4d sum = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
    for (int k = 1; k < 20; ++k) {
      term = term * a / k;
      sum += term;
    }
    for (int k = 0; k < squarings; ++k) sum = sum * sum;
    EXPECT_LT((ExpSE3(xi).ToMatrix() - sum).norm(), 1e-10);
  }
}

TEST(Rigid, AdjointMovesTwistsBetweenFrames) {
  std::mt19937 rng(5);
  const Rigid3d T = Rigid3d::FromRotationVector(RandomVector(rng, 1.0), RandomVector(rng, 2.0));
  Vector6d xi;
  xi << RandomVector(rng, 0.7), RandomVector(rng, 0.5);
  // T exp(xi) T^-1 == exp(Ad(T) xi)
  const Rigid3d lhs = T * ExpSE3(xi) * T.Inverse();
  const Rigid3d rhs = ExpSE3(Adjoint(T) * xi);
  EXPECT_LT((lhs.ToMatrix() - rhs.ToMatrix()).norm(), 1e-12);
}

TEST(Rigid, LeftJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(6);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d r = RandomVector(rng, 2.5);
    const Eigen::Matrix3d J = LeftJacobianSO3(r);
    // log(Exp(r + dr) Exp(r)^T) ~ J dr
    const auto left_increment = [&](const Eigen::VectorXd& dr) -> Eigen::VectorXd {
      return LogSO3(ExpSO3(r + dr) * ExpSO3(r).transpose());
    };
    ExpectJacobianNear(J, NumericJacobian(left_increment, Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(1e-6)),
                       "J_left_so3", 1e-7);
    EXPECT_LT((LeftJacobianInverseSO3(r) * J - Eigen::Matrix3d::Identity()).norm(), 1e-10);
  }
}

TEST(Rigid, RevoluteTwistRotatesAboutItsAxisThroughItsPoint) {
  const Eigen::Vector3d axis(0, 0, 1), point(1, 2, 0);
  const Rigid3d motion = ExpSE3(RevoluteTwist(axis, point) * M_PI / 2);
  // The point on the axis stays; a point one unit along x from it goes one unit along y.
  EXPECT_LT((motion * point - point).norm(), 1e-12);
  EXPECT_LT((motion * Eigen::Vector3d(2, 2, 5) - Eigen::Vector3d(1, 3, 5)).norm(), 1e-12);
}

TEST(Rigid, PointJacobianLeftTwistMatchesFiniteDifferences) {
  const Eigen::Vector3d p(0.3, -1.2, 0.8);
  const auto moved = [&](const Eigen::VectorXd& twist) -> Eigen::VectorXd { return ExpSE3(twist) * p; };
  ExpectJacobianNear(PointJacobianLeftTwist(p), NumericJacobian(moved, Vector6d::Zero(), Vector6d::Constant(1e-6)),
                     "J_point_twist", 1e-8);
}

// Points `reference` moved by `measured_from_reference`.
std::vector<Eigen::Vector3d> Moved(const Rigid3d& measured_from_reference, const std::vector<Eigen::Vector3d>& reference) {
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& p : reference) out.push_back(measured_from_reference * p);
  return out;
}

const Rigid3d kMotion = Rigid3d::FromRotationVector(Eigen::Vector3d(0.4, -1.1, 2.0), Eigen::Vector3d(0.3, -2.0, 1.2));

TEST(FitRigidTransform, RecoversTheMotionOfGeneralAndOfPlanarPoints) {
  std::mt19937 rng(8);
  std::vector<Eigen::Vector3d> general, planar;
  for (int i = 0; i < 6; ++i) {
    general.push_back(RandomVector(rng, 0.5));
    planar.push_back(Eigen::Vector3d(general.back().x(), general.back().y(), 0.2));
  }
  for (const auto* points : {&general, &planar}) {
    const int expected_rank = points == &general ? 3 : 2;
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    RigidFitSummary fit;
    ASSERT_TRUE(FitRigidTransform(*points, Moved(kMotion, *points), &R, &t, &fit));
    EXPECT_EQ(fit.num_pairs, 6);
    EXPECT_EQ(fit.rank, expected_rank) << fit.BriefReport();
    EXPECT_TRUE(fit.IsSolutionUsable());
    EXPECT_GT(fit.Conditioning(), 0.01);
    EXPECT_GE(fit.singular_values(0), fit.singular_values(1));
    EXPECT_GE(fit.singular_values(1), fit.singular_values(2));
    EXPECT_LT((R - kMotion.rotation).norm(), 1e-12) << "rank " << expected_rank;
    EXPECT_LT((t - kMotion.translation).norm(), 1e-12) << "rank " << expected_rank;
    // Without a summary the same fit.
    Eigen::Matrix3d R2;
    Eigen::Vector3d t2;
    ASSERT_TRUE(FitRigidTransform(*points, Moved(kMotion, *points), &R2, &t2));
    EXPECT_EQ(R2, R);
    EXPECT_EQ(t2, t);
  }
}

TEST(FitRigidTransform, MirroredPointsGiveAProperRotation) {
  // A reflection fits planar points exactly; Kabsch's sign correction still returns det +1, and for
  // points on a plane the proper rotation fits them exactly too.
  const std::vector<Eigen::Vector3d> reference = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {1, 1, 0}};
  std::vector<Eigen::Vector3d> mirrored;
  for (const Eigen::Vector3d& p : reference) mirrored.push_back(Eigen::Vector3d(p.x(), p.y(), -p.z()));
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  ASSERT_TRUE(FitRigidTransform(reference, mirrored, &R, &t));
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  for (size_t i = 0; i < reference.size(); ++i) EXPECT_LT((R * reference[i] + t - mirrored[i]).norm(), 1e-12);
}

TEST(FitRigidTransform, ReportsCollinearAndCoincidentPointsAsDegenerate) {
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {0.1, 0.2, 0.3}, {0.25, 0.5, 0.75}, {-0.1, -0.2, -0.3}};
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  RigidFitSummary fit;
  ASSERT_TRUE(FitRigidTransform(line, Moved(kMotion, line), &R, &t, &fit));
  EXPECT_EQ(fit.num_pairs, 4);
  EXPECT_EQ(fit.rank, 1) << fit.BriefReport();
  EXPECT_FALSE(fit.IsSolutionUsable());
  EXPECT_LT(fit.Conditioning(), 1e-6);
  // The points are still mapped onto each other (any rotation about the line would do).
  for (size_t i = 0; i < line.size(); ++i) EXPECT_LT((R * line[i] + t - kMotion * line[i]).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);

  const std::vector<Eigen::Vector3d> point(3, Eigen::Vector3d(0.1, 0.2, 0.3));
  ASSERT_TRUE(FitRigidTransform(point, Moved(kMotion, point), &R, &t, &fit));
  EXPECT_EQ(fit.rank, 0);
  EXPECT_EQ(fit.singular_values, Eigen::Vector3d::Zero());
  EXPECT_EQ(fit.Conditioning(), 0.0);
  EXPECT_FALSE(fit.IsSolutionUsable());
  EXPECT_LT((R * point[0] + t - kMotion * point[0]).norm(), 1e-12);

  // General reference points onto collinear measured ones: the smaller rank counts.
  std::mt19937 rng(9);
  std::vector<Eigen::Vector3d> general;
  for (int i = 0; i < 4; ++i) general.push_back(RandomVector(rng, 0.5));
  ASSERT_TRUE(FitRigidTransform(general, line, &R, &t, &fit));
  EXPECT_EQ(fit.rank, 1);
  EXPECT_FALSE(fit.IsSolutionUsable());
}

TEST(FitRigidTransform, UsesOnlyPairsFiniteInBothListsAndNeedsThree) {
  std::mt19937 rng(10);
  std::vector<Eigen::Vector3d> reference;
  for (int i = 0; i < 5; ++i) reference.push_back(RandomVector(rng, 0.5));
  std::vector<Eigen::Vector3d> measured = Moved(kMotion, reference);
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  reference[1] = nan;
  measured[3].x() = std::numeric_limits<double>::infinity();
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  RigidFitSummary fit;
  ASSERT_TRUE(FitRigidTransform(reference, measured, &R, &t, &fit));
  EXPECT_EQ(fit.num_pairs, 3);
  EXPECT_EQ(fit.rank, 2);  // three points span a plane
  EXPECT_TRUE(fit.IsSolutionUsable());
  EXPECT_LT((R - kMotion.rotation).norm(), 1e-12);
  EXPECT_NE(fit.BriefReport().find("3 point pairs, rank 2"), std::string::npos) << fit.BriefReport();

  // Two pairs: false, the outputs untouched, the summary still filled.
  measured[0] = nan;
  R = Eigen::Matrix3d::Constant(7.0);
  t = Eigen::Vector3d::Constant(7.0);
  EXPECT_FALSE(FitRigidTransform(reference, measured, &R, &t, &fit));
  EXPECT_EQ(R, Eigen::Matrix3d::Constant(7.0));
  EXPECT_EQ(t, Eigen::Vector3d::Constant(7.0));
  EXPECT_EQ(fit.num_pairs, 2);
  EXPECT_EQ(fit.rank, 1);
  EXPECT_FALSE(fit.IsSolutionUsable());
  EXPECT_FALSE(FitRigidTransform({}, {}, &R, &t, &fit));
  EXPECT_EQ(fit.num_pairs, 0);
  EXPECT_EQ(fit.rank, 0);
}

}  // namespace
}  // namespace legtrack
