#include "core/camera.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include <ceres/jet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "core/camera_io.h"
#include "core/distortion.h"
#include "core/error.h"
#include "core/yaml_io.h"
#include "tests/jacobian_check.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::ExpectJacobianNear;
using ::legtrack::test::NumericJacobian;
using ::testing::HasSubstr;

// Realistic lens distortions for a 1280 x 960 image at fx ~ 900 px (corner at normalised radius 0.89).
Distortion MildDistortion() { return {-0.12, 0.03, 3e-4, -2e-4, 0.002}; }
// A short wide-angle lens: ~11% barrel at the corners, the fold (det J = 0) beyond radius 1.5.
Distortion StrongDistortion() { return {-0.32, 0.11, 1e-3, -8e-4, -0.015}; }

Camera MakeCamera(const Distortion& distortion) {
  Camera camera;
  camera.name = "left";
  camera.width = 1280;
  camera.height = 960;
  camera.fx = 900.0;
  camera.fy = 905.5;
  camera.cx = 641.3;
  camera.cy = 478.6;
  camera.distortion = distortion;
  camera.cam_from_world = Rigid3d::FromRotationVector(Eigen::Vector3d(1.7, -0.3, 0.2), Eigen::Vector3d(0.3, 0.8, 3.1));
  return camera;
}

Eigen::Vector3d RandomVector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return Eigen::Vector3d(u(rng), u(rng), u(rng));
}

// A world point in front of `camera` whose normalised coordinates lie within `max_normalized`.
Eigen::Vector3d RandomPointInView(std::mt19937& rng, const Camera& camera, double max_normalized = 0.9) {
  std::uniform_real_distribution<double> u(-max_normalized, max_normalized), depth(0.5, 8.0);
  const double z = depth(rng);
  const Eigen::Vector3d in_cam(u(rng) * z, u(rng) * z * 0.75, z);
  return camera.cam_from_world.Inverse() * in_cam;
}

cv::Mat CameraMatrix(const Camera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
}
cv::Mat DistCoeffs(const Camera& camera) {
  const Distortion& d = camera.distortion;
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

// Forward-projection error (px) of an undistorted normalised point against the pixel it came from.
double ReprojectionError(const Camera& camera, const Eigen::Vector2d& normalized, const Eigen::Vector2d& pixel) {
  Eigen::Vector2d back;
  camera.ProjectPointInCam(Eigen::Vector3d(normalized.x(), normalized.y(), 1.0), &back);
  return (back - pixel).norm();
}

// ------------------------------------------------------------------------------------------------
// Projection against OpenCV.

TEST(Camera, ProjectionMatchesOpenCvProjectPoints) {
  for (const Distortion& distortion : {Distortion{}, MildDistortion(), StrongDistortion()}) {
    const Camera camera = MakeCamera(distortion);
    std::mt19937 rng(11);
    std::vector<cv::Point3d> object;
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 500; ++i) {
      points.push_back(RandomPointInView(rng, camera, 1.0));
      object.emplace_back(points.back().x(), points.back().y(), points.back().z());
    }
    const Eigen::Vector3d rvec = camera.cam_from_world.RotationVector();
    const Eigen::Vector3d& t = camera.cam_from_world.translation;
    std::vector<cv::Point2d> image;
    cv::Mat jacobian;
    cv::projectPoints(object, cv::Vec3d(rvec.x(), rvec.y(), rvec.z()), cv::Vec3d(t.x(), t.y(), t.z()),
                      CameraMatrix(camera), DistCoeffs(camera), image, jacobian);
    // OpenCV's Jacobian columns: rvec (3), tvec (3), fx fy (2), cx cy (2), k1 k2 p1 p2 k3 (5).
    ASSERT_EQ(jacobian.cols, 15);
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d pixel;
      Matrix23d J_pixel_point_world;
      Matrix26d J_pixel_twist;
      Matrix29d J_pixel_intrinsics;
      ASSERT_TRUE(camera.Project(points[i], &pixel, &J_pixel_point_world, &J_pixel_twist, &J_pixel_intrinsics));
      EXPECT_NEAR(pixel.x(), image[i].x, 1e-9);
      EXPECT_NEAR(pixel.y(), image[i].y, 1e-9);
      for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 9; ++c) {
          const double expected = jacobian.at<double>(2 * i + r, 6 + c);
          EXPECT_NEAR(J_pixel_intrinsics(r, c), expected, 1e-9 * std::max(1.0, std::abs(expected)))
              << "intrinsics column " << c;
        }
        // d pixel / d t is d pixel / d X_cam, the translation part of the left twist.
        for (int c = 0; c < 3; ++c) {
          const double expected = jacobian.at<double>(2 * i + r, 3 + c);
          EXPECT_NEAR(J_pixel_twist(r, 3 + c), expected, 1e-9 * std::max(1.0, std::abs(expected)));
        }
      }
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Undistortion.

TEST(Camera, UndistortionMatchesOpenCvUndistortPointsWithTightTermination) {
  const Camera camera = MakeCamera(MildDistortion());
  std::vector<cv::Point2d> pixels;
  for (double v = -0.5; v <= camera.height - 0.5; v += 40.0) {
    for (double u = -0.5; u <= camera.width - 0.5; u += 40.0) pixels.emplace_back(u, v);
  }
  std::vector<cv::Point2d> normalized;
  // OpenCV's EPS criterion is the reprojection error in pixels; 1000 iterations of its fixed-point
  // scheme reach it for mild distortion.
  cv::undistortPoints(pixels, normalized, CameraMatrix(camera), DistCoeffs(camera), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-12));
  for (size_t i = 0; i < pixels.size(); ++i) {
    const UndistortResult ours = camera.PixelToNormalized(Eigen::Vector2d(pixels[i].x, pixels[i].y));
    ASSERT_TRUE(ours.IsUsable());
    EXPECT_LE(ours.iterations, 6);
    EXPECT_NEAR(ours.normalized.x(), normalized[i].x, 1e-11) << "pixel " << pixels[i];
    EXPECT_NEAR(ours.normalized.y(), normalized[i].y, 1e-11) << "pixel " << pixels[i];
  }
}

TEST(Camera, UndistortionIsMoreAccurateThanOpenCvsDefaultForStrongDistortion) {
  // OpenCV's default (5 fixed-point iterations) leaves pixel-level errors at the corners of a
  // strongly distorted image; its linearly converging iteration needs ~100 iterations to reach what
  // Newton reaches in at most 5-8 (measured here: ours 1e-12 px, default 1.6 px, 100 iterations 3e-13 px).
  const Camera camera = MakeCamera(StrongDistortion());
  std::vector<cv::Point2d> pixels;
  for (double v = -0.5; v <= camera.height - 0.5; v += 20.0) {
    for (double u = -0.5; u <= camera.width - 0.5; u += 20.0) pixels.emplace_back(u, v);
  }
  std::vector<cv::Point2d> opencv_default, opencv_100;
  cv::undistortPoints(pixels, opencv_default, CameraMatrix(camera), DistCoeffs(camera));
  cv::undistortPoints(pixels, opencv_100, CameraMatrix(camera), DistCoeffs(camera), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 100, 0));
  double ours_max = 0.0, default_max = 0.0, opencv_100_max = 0.0;
  int ours_iterations = 0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d pixel(pixels[i].x, pixels[i].y);
    const UndistortResult ours = camera.PixelToNormalized(pixel);
    ASSERT_TRUE(ours.IsUsable()) << UndistortStatusToString(ours.status);
    ours_iterations = std::max(ours_iterations, ours.iterations);
    ours_max = std::max(ours_max, ReprojectionError(camera, ours.normalized, pixel));
    default_max = std::max(
        default_max, ReprojectionError(camera, Eigen::Vector2d(opencv_default[i].x, opencv_default[i].y), pixel));
    opencv_100_max = std::max(
        opencv_100_max, ReprojectionError(camera, Eigen::Vector2d(opencv_100[i].x, opencv_100[i].y), pixel));
  }
  RecordProperty("ours_max_px", std::to_string(ours_max));
  RecordProperty("opencv_default_max_px", std::to_string(default_max));
  RecordProperty("opencv_100_iterations_max_px", std::to_string(opencv_100_max));
  EXPECT_LT(ours_max, 1e-11);
  EXPECT_LE(ours_iterations, 8);
  EXPECT_GT(default_max, 0.1);  // why we do not use OpenCV's default
  EXPECT_LT(opencv_100_max, 1e-11);  // both converge to the same points given enough iterations
}

TEST(Camera, PixelsWithoutAnInverseAreReportedWhereOpenCvReturnsAWrongPoint) {
  // With k1 = -0.4 the radial function peaks at a distorted radius of ~0.74 < 0.89 (the corners):
  // no ray maps to the corner pixels under this model. OpenCV returns a point whose reprojection
  // misses by hundreds of pixels; we report kNotConverged.
  Distortion too_strong = StrongDistortion();
  too_strong.k1 = -0.4;
  const Camera camera = MakeCamera(too_strong);
  const std::vector<cv::Point2d> corner = {cv::Point2d(-0.5, -0.5)};
  std::vector<cv::Point2d> opencv;
  cv::undistortPoints(corner, opencv, CameraMatrix(camera), DistCoeffs(camera), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 1000, 0));
  const Eigen::Vector2d pixel(-0.5, -0.5);
  EXPECT_GT(ReprojectionError(camera, Eigen::Vector2d(opencv[0].x, opencv[0].y), pixel), 1.0);
  const UndistortResult ours = camera.PixelToNormalized(pixel);
  EXPECT_EQ(ours.status, UndistortStatus::kNotConverged) << UndistortStatusToString(ours.status);
  Ray3d ray;
  EXPECT_EQ(camera.PixelToRay(pixel, &ray), UndistortStatus::kNotConverged);
  // The image centre of the same camera is fine.
  EXPECT_EQ(camera.PixelToRay(Eigen::Vector2d(640, 480), &ray), UndistortStatus::kConverged);
}

TEST(Camera, UndistortOfDistortIsTheIdentityInsideTheFold) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.1, 1.1);
  for (const Distortion& d : {MildDistortion(), StrongDistortion()}) {
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector2d x(u(rng), u(rng));
      const UndistortResult result = Undistort(d, Distort(d, x));
      ASSERT_EQ(result.status, UndistortStatus::kConverged) << x.transpose();
      EXPECT_LT((result.normalized - x).norm(), 1e-13) << x.transpose();
    }
  }
}

TEST(Camera, UndistortWithoutDistortionReturnsTheInputInZeroIterations) {
  const UndistortResult result = Undistort(Distortion{}, Eigen::Vector2d(0.3, -0.2));
  EXPECT_EQ(result.status, UndistortStatus::kConverged);
  EXPECT_EQ(result.iterations, 0);
  EXPECT_EQ(result.normalized, Eigen::Vector2d(0.3, -0.2));
}

TEST(Camera, UndistortReportsNoSolutionBeyondTheMaximumBarrelRadius) {
  // r (1 - 0.5 r^2) peaks at r = sqrt(2/3) with value 0.544: distorted radii above it have no inverse.
  const Distortion barrel{-0.5, 0.0, 0.0, 0.0, 0.0};
  const UndistortResult none = Undistort(barrel, Eigen::Vector2d(0.7, 0.0));
  EXPECT_EQ(none.status, UndistortStatus::kNotConverged);
  EXPECT_FALSE(none.IsUsable());
  EXPECT_GT(none.residual, 1e-3);
  // Far outside, the only real solution is on the folded branch (r < -sqrt(2/3), mirrored).
  const UndistortResult folded = Undistort(barrel, Eigen::Vector2d(5.0, 0.0));
  EXPECT_EQ(folded.status, UndistortStatus::kBeyondFold) << UndistortStatusToString(folded.status);
  EXPECT_FALSE(folded.IsUsable());
  EXPECT_LT(folded.normalized.x(), -std::sqrt(2.0 / 3.0));
  // Inside the valid range the inner solution is found.
  const UndistortResult inner = Undistort(barrel, Eigen::Vector2d(0.5, 0.0));
  EXPECT_EQ(inner.status, UndistortStatus::kConverged);
  EXPECT_LT(std::abs(inner.normalized.x()), std::sqrt(2.0 / 3.0));
  EXPECT_STREQ(UndistortStatusToString(UndistortStatus::kBeyondFold), "beyond_fold");
}

TEST(Camera, PixelToRayAndBackRoundTripsBelow1e9PixelsOverTheWholeImage) {
  for (const Distortion& distortion : {MildDistortion(), StrongDistortion()}) {
    const Camera camera = MakeCamera(distortion);
    double max_error = 0.0;
    int max_iterations = 0;
    for (double v = -0.5; v <= camera.height - 0.5; v += 4.0) {
      for (double u = -0.5; u <= camera.width - 0.5; u += 4.0) {
        const Eigen::Vector2d pixel(u, v);
        const UndistortResult undistorted = camera.PixelToNormalized(pixel);
        max_iterations = std::max(max_iterations, undistorted.iterations);
        Ray3d ray;
        ASSERT_EQ(camera.PixelToRay(pixel, &ray), UndistortStatus::kConverged) << pixel.transpose();
        EXPECT_NEAR(ray.direction.norm(), 1.0, 1e-15);
        Eigen::Vector2d back;
        ASSERT_TRUE(camera.Project(ray.PointAt(2.5), &back));
        max_error = std::max(max_error, (back - pixel).norm());
      }
    }
    EXPECT_LT(max_error, 1e-9) << "k1 = " << distortion.k1;
    EXPECT_LE(max_iterations, 8);
  }
}

// ------------------------------------------------------------------------------------------------
// Jacobians against central finite differences at random points and poses.

TEST(Camera, DistortionJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (const Distortion& d : {MildDistortion(), StrongDistortion(), Distortion{0.2, -0.1, 0.01, -0.02, 0.05}}) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector2d x(u(rng), u(rng));
      Eigen::Matrix2d J;
      Distort(d, x, &J);
      const auto f = [&](const Eigen::VectorXd& p) -> Eigen::VectorXd { return Distort(d, p.head<2>()); };
      ExpectJacobianNear(J, NumericJacobian(f, x, Eigen::Vector2d::Constant(1e-6)), "J_distorted_normalized");
    }
  }
}

// core/distortion.h's templated formula in ceres::Jet (as the calibration's cost evaluates it):
// the camera's value, and derivatives equal to its analytic Jacobians in the point
// (J_distorted_normalized) and in the coefficients (J_pixel_intrinsics' distortion columns / f).
TEST(Camera, TemplatedDistortionInJetsGivesTheCamerasValueAndAnalyticJacobians) {
  using Jet = ceres::Jet<double, 7>;  // derivatives in x, y, k1, k2, p1, p2, k3
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (const Distortion& d : {MildDistortion(), StrongDistortion(), Distortion{0.2, -0.1, 0.01, -0.02, 0.05}}) {
    const Camera camera = MakeCamera(d);
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector2d x(u(rng), u(rng));
      const Vector5d k = d.ToVector();
      const Jet jx(x.x(), 0), jy(x.y(), 1);
      const Jet jk[5] = {Jet(k(0), 2), Jet(k(1), 3), Jet(k(2), 4), Jet(k(3), 5), Jet(k(4), 6)};
      Jet xd, yd;
      DistortNormalized(jk, jx, jy, &xd, &yd);

      Eigen::Matrix2d J_distorted_normalized;
      const Eigen::Vector2d distorted = Distort(d, x, &J_distorted_normalized);
      EXPECT_EQ(xd.a, distorted.x());
      EXPECT_EQ(yd.a, distorted.y());
      Eigen::Matrix<double, 2, 7> J_jet;
      J_jet.row(0) = xd.v.transpose();
      J_jet.row(1) = yd.v.transpose();
      ExpectJacobianNear(J_distorted_normalized, J_jet.leftCols<2>(), "d distorted / d normalized", 1e-12);

      Eigen::Vector2d pixel;
      Matrix29d J_pixel_intrinsics;
      ASSERT_TRUE(camera.ProjectPointInCam(Eigen::Vector3d(x.x(), x.y(), 1.0), &pixel, nullptr, &J_pixel_intrinsics));
      Eigen::Matrix<double, 2, 5> J_distorted_coefficients;
      J_distorted_coefficients.row(0) = J_pixel_intrinsics.row(0).tail<5>() / camera.fx;
      J_distorted_coefficients.row(1) = J_pixel_intrinsics.row(1).tail<5>() / camera.fy;
      ExpectJacobianNear(J_distorted_coefficients, J_jet.rightCols<5>(), "d distorted / d (k1, k2, p1, p2, k3)",
                         1e-12);
    }
  }
}

TEST(Camera, ProjectionJacobiansMatchFiniteDifferencesAtRandomPointsAndPoses) {
  std::mt19937 rng(14);
  for (int trial = 0; trial < 40; ++trial) {
    Camera camera = MakeCamera(trial % 2 ? MildDistortion() : StrongDistortion());
    camera.cam_from_world = Rigid3d::FromRotationVector(RandomVector(rng, 2.5), RandomVector(rng, 3.0));
    camera.cx += RandomVector(rng, 20.0).x();
    const Eigen::Vector3d point_in_world = RandomPointInView(rng, camera, 1.0);
    const Eigen::Vector3d point_in_cam = camera.cam_from_world * point_in_world;

    Eigen::Vector2d pixel;
    Matrix23d J_pixel_point_world, J_pixel_point_cam;
    Matrix26d J_pixel_twist;
    Matrix29d J_pixel_intrinsics, J_pixel_intrinsics_cam;
    ASSERT_TRUE(camera.Project(point_in_world, &pixel, &J_pixel_point_world, &J_pixel_twist, &J_pixel_intrinsics));
    ASSERT_TRUE(camera.ProjectPointInCam(point_in_cam, &pixel, &J_pixel_point_cam, &J_pixel_intrinsics_cam));
    EXPECT_LT((J_pixel_intrinsics - J_pixel_intrinsics_cam).norm(), 1e-12);

    const auto project_world = [&](const Eigen::VectorXd& X) -> Eigen::VectorXd {
      Eigen::Vector2d p;
      camera.Project(X.head<3>(), &p);
      return p;
    };
    ExpectJacobianNear(J_pixel_point_world,
                       NumericJacobian(project_world, point_in_world, Eigen::Vector3d::Constant(1e-6)),
                       "J_pixel_point_world");

    const auto project_cam = [&](const Eigen::VectorXd& X) -> Eigen::VectorXd {
      Eigen::Vector2d p;
      camera.ProjectPointInCam(X.head<3>(), &p);
      return p;
    };
    ExpectJacobianNear(J_pixel_point_cam,
                       NumericJacobian(project_cam, point_in_cam, Eigen::Vector3d::Constant(1e-6)),
                       "J_pixel_point_cam");

    const auto project_twist = [&](const Eigen::VectorXd& xi) -> Eigen::VectorXd {
      Camera moved = camera;
      moved.cam_from_world = ExpSE3(xi.head<6>()) * camera.cam_from_world;
      Eigen::Vector2d p;
      moved.Project(point_in_world, &p);
      return p;
    };
    ExpectJacobianNear(J_pixel_twist, NumericJacobian(project_twist, Vector6d::Zero(), Vector6d::Constant(1e-7)),
                       "J_pixel_twist");

    const auto project_intrinsics = [&](const Eigen::VectorXd& k) -> Eigen::VectorXd {
      Camera changed = camera;
      changed.SetIntrinsicsVector(k.head<9>());
      Eigen::Vector2d p;
      changed.Project(point_in_world, &p);
      return p;
    };
    Vector9d h;
    h << 1e-4, 1e-4, 1e-4, 1e-4, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7;
    ExpectJacobianNear(J_pixel_intrinsics, NumericJacobian(project_intrinsics, camera.IntrinsicsVector(), h),
                       "J_pixel_intrinsics");
  }
}

TEST(Camera, IntrinsicsVectorRoundTripsInJacobianColumnOrder) {
  Camera camera = MakeCamera(MildDistortion());
  const Vector9d v = camera.IntrinsicsVector();
  EXPECT_EQ(v(0), camera.fx);
  EXPECT_EQ(v(3), camera.cy);
  EXPECT_EQ(v(6), camera.distortion.p1);
  EXPECT_EQ(v(8), camera.distortion.k3);
  Vector9d w = v * 1.1;
  camera.SetIntrinsicsVector(w);
  EXPECT_EQ(camera.IntrinsicsVector(), w);
}

// ------------------------------------------------------------------------------------------------
// Points behind the camera.

TEST(Camera, PointsBehindOrOnThePrincipalPlaneAreReportedNotProjected) {
  const Camera camera = MakeCamera(MildDistortion());
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  for (const double z : {-2.0, -1e-9, 0.0}) {
    Eigen::Vector2d pixel;
    Matrix23d J_point;
    Matrix26d J_twist;
    Matrix29d J_intrinsics;
    EXPECT_FALSE(camera.Project(world_from_cam * Eigen::Vector3d(0.1, 0.2, z), &pixel, &J_point, &J_twist,
                                &J_intrinsics));
    EXPECT_TRUE(std::isnan(pixel.x()) && std::isnan(pixel.y()));
    EXPECT_TRUE(J_point.isZero() && J_twist.isZero() && J_intrinsics.isZero());
  }
  Eigen::Vector2d pixel;
  EXPECT_FALSE(camera.ProjectPointInCam(Eigen::Vector3d(0.0, 0.0, std::nan("")), &pixel));
  EXPECT_TRUE(camera.ProjectPointInCam(Eigen::Vector3d(0.0, 0.0, 1e-6), &pixel));
  EXPECT_NEAR(pixel.x(), camera.cx, 1e-9);
  EXPECT_NEAR(pixel.y(), camera.cy, 1e-9);
}

TEST(Camera, PixelCentresAreAtIntegerCoordinates) {
  Camera camera = MakeCamera(Distortion{});
  camera.cam_from_world = Rigid3d::Identity();
  EXPECT_TRUE(camera.InImage(Eigen::Vector2d(-0.5, -0.5)));
  EXPECT_TRUE(camera.InImage(Eigen::Vector2d(1279.5, 959.5)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(1279.6, 0.0)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(0.0, 0.0), 1.0));
  // The optical axis lands on (cx, cy) unchanged (no half-pixel shift), as in OpenCV.
  Eigen::Vector2d pixel;
  ASSERT_TRUE(camera.Project(Eigen::Vector3d(0.0, 0.0, 2.0), &pixel));
  EXPECT_EQ(pixel, Eigen::Vector2d(camera.cx, camera.cy));
}

// ------------------------------------------------------------------------------------------------
// Pluecker lines.

TEST(PlueckerLine, ResidualIsZeroForPointsOnThePixelRay) {
  const Camera camera = MakeCamera(StrongDistortion());
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> u(0.0, 1279.0), v(0.0, 959.0), s(0.3, 10.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d pixel(u(rng), v(rng));
    PlueckerLine line;
    ASSERT_EQ(camera.PixelToPlueckerLine(pixel, &line), UndistortStatus::kConverged);
    EXPECT_NEAR(line.direction.norm(), 1.0, 1e-15);
    const Eigen::Vector3d on_ray = camera.CentreInWorld() + s(rng) * line.direction;
    EXPECT_LT(line.Residual(on_ray).norm(), 1e-12);
    EXPECT_LT(line.Residual(camera.CentreInWorld()).norm(), 1e-12);
    // The point projects back onto the pixel.
    Eigen::Vector2d back;
    ASSERT_TRUE(camera.Project(on_ray, &back));
    EXPECT_LT((back - pixel).norm(), 1e-9);
  }
}

TEST(PlueckerLine, ResidualNormEqualsDistanceAndHasRankTwo) {
  std::mt19937 rng(16);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d c = RandomVector(rng, 3.0), d = RandomVector(rng, 2.0);
    const PlueckerLine line = PlueckerLine::FromPointAndDirection(c, d);
    EXPECT_NEAR(line.direction.norm(), 1.0, 1e-15);
    const Eigen::Vector3d X = RandomVector(rng, 5.0);
    // Distance by the textbook formula |(X - c) x d| / |d|.
    const double distance = (X - c).cross(d).norm() / d.norm();
    EXPECT_NEAR(line.Residual(X).norm(), distance, 1e-12);
    EXPECT_NEAR(line.Distance(X), distance, 1e-12);
    EXPECT_NEAR((line.ClosestPoint(X) - X).norm(), distance, 1e-12);
    EXPECT_LT(line.Residual(line.ClosestPoint(X)).norm(), 1e-12);
    // Three equations of rank 2: the residual is orthogonal to d, and so is every Jacobian column.
    EXPECT_NEAR(line.Residual(X).dot(line.direction), 0.0, 1e-12);
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(line.J_residual_point());
    EXPECT_NEAR(svd.singularValues()(2), 0.0, 1e-12);
    EXPECT_NEAR(svd.singularValues()(1), 1.0, 1e-12);
    // The moment does not depend on which point of the line built it.
    const PlueckerLine shifted = PlueckerLine::FromPointAndDirection(c + 1.7 * d, -3.0 * d);
    EXPECT_LT((shifted.direction + line.direction).norm(), 1e-12);
    EXPECT_LT((shifted.moment + line.moment).norm(), 1e-12);
    const PlueckerLine two = PlueckerLine::FromTwoPoints(c, c + 0.4 * d);
    EXPECT_LT((two.direction - line.direction).norm(), 1e-12);
    EXPECT_LT((two.moment - line.moment).norm(), 1e-12);
    EXPECT_LT(line.Residual(line.PointClosestToOrigin()).norm(), 1e-12);
  }
}

TEST(PlueckerLine, ResidualJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(17);
  for (int i = 0; i < 20; ++i) {
    const PlueckerLine line = PlueckerLine::FromPointAndDirection(RandomVector(rng, 3.0), RandomVector(rng, 1.0));
    const auto f = [&](const Eigen::VectorXd& X) -> Eigen::VectorXd { return line.Residual(X.head<3>()); };
    ExpectJacobianNear(line.J_residual_point(),
                       NumericJacobian(f, RandomVector(rng, 4.0), Eigen::Vector3d::Constant(1e-6)),
                       "J_residual_point");
  }
}

TEST(PlueckerLine, TransformedLineContainsTheTransformedPoints) {
  std::mt19937 rng(18);
  const Rigid3d b_from_a = Rigid3d::FromRotationVector(RandomVector(rng, 2.0), RandomVector(rng, 2.0));
  const Eigen::Vector3d p = RandomVector(rng, 2.0), q = RandomVector(rng, 2.0);
  const PlueckerLine in_b = PlueckerLine::FromTwoPoints(p, q).Transformed(b_from_a);
  const PlueckerLine expected = PlueckerLine::FromTwoPoints(b_from_a * p, b_from_a * q);
  EXPECT_LT((in_b.direction - expected.direction).norm(), 1e-12);
  EXPECT_LT((in_b.moment - expected.moment).norm(), 1e-12);
}

TEST(PlueckerLineDeathTest, ZeroDirectionIsAProgrammingError) {
  EXPECT_DEATH(PlueckerLine::FromTwoPoints(Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones()), "direction");
}

// ------------------------------------------------------------------------------------------------
// Validation and YAML.

TEST(Camera, ValidateNamesTheFirstProblem) {
  Camera camera = MakeCamera(MildDistortion());
  EXPECT_EQ(camera.Validate(), "");
  camera.fy = -1.0;
  EXPECT_THAT(camera.Validate(), HasSubstr("focal lengths must be positive"));
  camera = MakeCamera(MildDistortion());
  camera.cam_from_world.rotation(0, 1) += 1e-4;
  EXPECT_THAT(camera.Validate(), HasSubstr("R must be a rotation"));
  EXPECT_THAT(Camera{}.Validate(), HasSubstr("no name"));
}

std::string RigText(const std::vector<Camera>& cameras) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const Camera& camera : cameras) EmitCamera(out, camera);
  out << YAML::EndSeq << YAML::EndMap;
  return out.c_str();
}

TEST(CameraYaml, WrittenCamerasRereadExactly) {
  Camera right = MakeCamera(StrongDistortion());
  right.name = "right";
  right.cam_from_world = Rigid3d::FromRotationVector(Eigen::Vector3d(0.1, 2.9, -0.4), Eigen::Vector3d(-1.0 / 3, 0, 7));
  const std::vector<Camera> cameras = {MakeCamera(MildDistortion()), right};
  const std::string text = RigText(cameras);
  const YamlFile file = YamlFile::Parse(text, "rig.yaml");
  const std::vector<YamlMap> entries = file.RootMap().MapList("cameras");
  ASSERT_EQ(entries.size(), 2u);
  for (size_t i = 0; i < entries.size(); ++i) {
    const Camera back = ReadCamera(entries[i]);
    EXPECT_EQ(back.name, cameras[i].name);
    EXPECT_EQ(back.width, cameras[i].width);
    EXPECT_EQ(back.height, cameras[i].height);
    EXPECT_EQ(back.IntrinsicsVector(), cameras[i].IntrinsicsVector());
    EXPECT_EQ(back.cam_from_world.rotation, cameras[i].cam_from_world.rotation);
    EXPECT_EQ(back.cam_from_world.translation, cameras[i].cam_from_world.translation);
  }
  EXPECT_THAT(text, HasSubstr("image_size: [1280, 960]"));
}

TEST(CameraYaml, BadEntriesNameFileLineAndKey) {
  const std::string good =
      "cameras:\n"
      "  - name: left\n"
      "    image_size: [640, 480]\n"
      "    K: [500, 500, 319.5, 239.5]\n"
      "    dist: [0, 0, 0, 0, 0]\n"
      "    R: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
      "    t: [0, 0, 0]\n";
  const auto read = [](const std::string& text) {
    const YamlFile file = YamlFile::Parse(text, "rig.yaml");
    return ReadCamera(file.RootMap().MapList("cameras")[0]);
  };
  EXPECT_EQ(read(good).cx, 319.5);
  const auto replace = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    return text;
  };
  EXPECT_THAT(ErrorOf([&] { read(replace("K: [500,", "K: [-500,")); }),
              HasSubstr("rig.yaml:4:5 (key 'cameras[0].K'): focal lengths fx, fy must be positive"));
  EXPECT_THAT(ErrorOf([&] { read(replace("[640, 480]", "[640, 0]")); }),
              HasSubstr("rig.yaml:3:5 (key 'cameras[0].image_size'): image size must be positive"));
  EXPECT_THAT(ErrorOf([&] { read(replace("R: [1, 0, 0,", "R: [1, 0.01, 0,")); }),
              HasSubstr("rig.yaml:6:5 (key 'cameras[0].R'): R is not a rotation"));
  // A reflection is orthonormal but has det -1.
  EXPECT_THAT(ErrorOf([&] { read(replace("0, 0, 0, 1]", "0, 0, 0, -1]")); }), HasSubstr("det R = -1"));
  EXPECT_THAT(ErrorOf([&] { read(replace("dist: [0, 0, 0, 0, 0]", "dist: [0, 0, 0, 0]")); }),
              HasSubstr("expected 5 numbers, found 4"));
  EXPECT_THAT(ErrorOf([&] { read(replace("    t: [0, 0, 0]\n", "")); }), HasSubstr("missing key 'cameras[0].t'"));
  EXPECT_THAT(ErrorOf([&] { read(good + "    skew: 0\n"); }), HasSubstr("rig.yaml:8:5: unknown key 'cameras[0].skew'"));
  EXPECT_THAT(ErrorOf([&] { read(replace("name: left", "name: a/b")); }), HasSubstr("contains '/'"));
  // Rounded to 7 digits, a real rotation is accepted.
  const std::string rounded = replace("R: [1, 0, 0, 0, 1, 0, 0, 0, 1]",
                                      "R: [0.8660254, -0.5, 0, 0.5, 0.8660254, 0, 0, 0, 1]");
  EXPECT_NEAR(read(rounded).cam_from_world.rotation(0, 0), 0.8660254, 0);
}

TEST(Camera, UndistortStatusNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({UndistortStatus::kConverged, UndistortStatus::kNotConverged, UndistortStatus::kBeyondFold},
                                 UndistortStatusToString, StringToUndistortStatus);
}

}  // namespace
}  // namespace legtrack
