// Pinhole camera with OpenCV's distortion model, its analytic Jacobians, and the back-projection of a
// pixel into a world ray and Pluecker line (the tracker's point-on-line constraint).
//
// Conventions (DESIGN.md "Conventions that cross stages"):
// - Frames: cam_from_world maps world points into the camera frame, X_cam = R X_world + t (OpenCV).
//   The camera looks along +z_cam, x_cam to the right of the image, y_cam down the image.
// - Pixels: OpenCV's convention. Pixel centres are at integer coordinates: the centre of the top-left
//   pixel is (0, 0), u grows to the right (columns), v downwards (rows), and an image of width w and
//   height h covers [-0.5, w - 0.5] x [-0.5, h - 0.5]. cx, cy are in the same convention, so an OpenCV
//   calibration's K is used unchanged.
// - Units: metres for points, pixels for pixels and fx fy cx cy, radians for the twist's rotation.
//   "Normalised" coordinates are x = X_cam / Z_cam, y = Y_cam / Z_cam (dimensionless); "distorted
//   normalised" ones are (u - cx) / fx, (v - cy) / fy.
// - Distortion (OpenCV's "plumb bob", Brown-Conrady), for a normalised point (x, y), r^2 = x^2 + y^2:
//     x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//     y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx, v = fy y_d + cy (no skew), as in cv::projectPoints.
// - Twists: (omega, v), rotation first, as in core/rigid.h. The pose Jacobian is w.r.t. a left
//   perturbation of cam_from_world: cam_from_world <- ExpSE3(xi) * cam_from_world, at xi = 0.
//
// Projection and its Jacobians are inline and allocation-free: the tracker calls them per contour
// point and iteration. Undistortion, rays and lines are in camera.cc (they iterate).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>

#include "core/distortion.h"
#include "core/rigid.h"

namespace legtrack {

using Vector5d = Eigen::Matrix<double, 5, 1>;
using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix23d = Eigen::Matrix<double, 2, 3>;
using Matrix26d = Eigen::Matrix<double, 2, 6>;
using Matrix29d = Eigen::Matrix<double, 2, 9>;

// OpenCV's five distortion coefficients, in OpenCV's order (k1, k2, p1, p2, k3). All zero: no
// distortion.
struct Distortion {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;

  bool IsZero() const { return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0; }
  Vector5d ToVector() const { return Vector5d(k1, k2, p1, p2, k3); }
  static Distortion FromVector(const Vector5d& v) { return {v(0), v(1), v(2), v(3), v(4)}; }
};

// Applies the distortion to a normalised point (x, y) (formula in the file comment, evaluated by
// core/distortion.h's DistortNormalized) and returns the distorted normalised point.
// J_distorted_normalized (2x2, optional) is d(x_d, y_d)/d(x, y).
inline Eigen::Vector2d Distort(const Distortion& d, const Eigen::Vector2d& normalized,
                               Eigen::Matrix2d* J_distorted_normalized = nullptr) {
  const double x = normalized.x(), y = normalized.y();
  const double k[5] = {d.k1, d.k2, d.p1, d.p2, d.k3};
  Eigen::Vector2d distorted;
  DistortNormalized(k, x, y, &distorted.x(), &distorted.y());
  if (J_distorted_normalized != nullptr) {
    const double x2 = x * x, y2 = y * y, xy = x * y;
    const double r2 = x2 + y2;
    const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    // d(radial)/d(r^2); d(r^2)/dx = 2x.
    const double radial_r2 = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);
    Eigen::Matrix2d& J = *J_distorted_normalized;
    J(0, 0) = radial + 2.0 * x2 * radial_r2 + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
    J(0, 1) = 2.0 * xy * radial_r2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
    J(1, 0) = J(0, 1);  // the tangential and radial terms give a symmetric Jacobian
    J(1, 1) = radial + 2.0 * y2 * radial_r2 + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
  }
  return distorted;
}

// Options of the undistortion (inverse of Distort).
//
// Method: Newton's method on F(x) = Distort(x) - x_d with the analytic 2x2 Jacobian, started at
// x = x_d, with step halving whenever a full step does not reduce |F|. It converges quadratically
// (at most 4 iterations over a 1280x960 image with ~11% barrel distortion at the corners; up to ~12
// right next to the fold), where OpenCV's cv::undistortPoints uses a fixed-point iteration that
// converges linearly and stops after 5 iterations by default (1.6 px error at the corners of that
// image; see tests/core/camera_test.cc).
struct UndistortOptions {
  // Maximum number of Newton iterations. Range >= 1. Increase only for distortions far outside the
  // usual lens range; each iteration costs one Distort with Jacobian (~20 flops).
  int max_iterations = 20;
  // Stopping rule: converged once |Distort(x) - x_d| <= tolerance * max(1, |x_d|) (normalised units;
  // 1e-15 is ~1e-12 px at fx = 1000 px, a few ulps of x_d). Because rounding can keep |F| from
  // reaching that, the iteration also counts as converged at the rounding floor of double precision:
  // when the full Newton step is below 4 eps (1 + |x|), or when no step reduces |F| any more while
  // |F| <= 64 eps max(1, |x_d|). Range > 0; larger values typically save one iteration.
  double tolerance = 1e-15;
};

enum class UndistortStatus {
  // The stopping rule held and the (symmetric) Jacobian of Distort at the solution is positive
  // definite, as it is at the image centre (J = I there): the solution is on the lens model's
  // invertible branch.
  kConverged,
  // max_iterations were used up, or no step could reduce |F| (no solution exists: e.g. with barrel
  // distortion, k1 < 0, the radial function has a maximum radius and pixels beyond it have no inverse).
  // The returned point is the iterate with the smallest |F|; do not use it as a ray.
  kNotConverged,
  // The equation is solved, but at a point where d Distort / dx is not positive definite: beyond the
  // radius at which the polynomial model folds back on itself (one eigenvalue <= 0) or on the branch
  // that mirrors the image through the centre (both < 0). Such points lie far outside the calibrated
  // field of view (strong distortion, far outside the image); the model is not a valid lens there.
  // The check is local: a polynomial that turns back up again even further out is not detected.
  kBeyondFold,
};
const char* UndistortStatusToString(UndistortStatus status);
// InputError naming `where`, listing the valid names, for another name.
UndistortStatus StringToUndistortStatus(const std::string& name, const std::string& where = "undistort status");

struct UndistortResult {
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();  // undistorted normalised point (x, y)
  UndistortStatus status = UndistortStatus::kNotConverged;
  int iterations = 0;     // Newton iterations performed
  double residual = 0.0;  // |Distort(normalized) - x_d| at the returned point (normalised units)

  bool IsUsable() const { return status == UndistortStatus::kConverged; }
};

// Inverse of Distort: the normalised point x with Distort(d, x) = distorted_normalized (see
// UndistortOptions for the method and stopping rule, UndistortStatus for the outcomes). With zero
// distortion returns the input, converged, in 0 iterations.
UndistortResult Undistort(const Distortion& d, const Eigen::Vector2d& distorted_normalized,
                          const UndistortOptions& options = {});
// The same iteration started at `start` instead of x_d (same stopping rule and status): for callers
// that know a point close to the solution, e.g. a neighbouring pixel's undistortion moved by the
// local Jacobian (render/textured_scene.cc's ray table), where it saves most of the iterations.
UndistortResult Undistort(const Distortion& d, const Eigen::Vector2d& distorted_normalized,
                          const Eigen::Vector2d& start, const UndistortOptions& options = {});

// An oriented line in 3-D in Pluecker coordinates: unit direction d and moment m = c x d for any point
// c on the line (the moment does not depend on which point). Both are in the same frame (the frame the
// producer names; Camera::PixelToPlueckerLine gives world lines). The constructors normalise d, so
// |Residual(X)| is the distance of X from the line in metres.
struct PlueckerLine {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();

  // Line through `point` along `direction` (any length > 0; normalised here). Aborts on a zero
  // direction (a programming error).
  static PlueckerLine FromPointAndDirection(const Eigen::Vector3d& point, const Eigen::Vector3d& direction);
  // Line through `from` and `to`, directed from `from` to `to` (the points must differ).
  static PlueckerLine FromTwoPoints(const Eigen::Vector3d& from, const Eigen::Vector3d& to);

  // The point-on-line constraint of the tracker: X x d - m (3-vector, metres), zero iff X is on the
  // line. It equals (X - c) x d, is orthogonal to d (so the three equations have rank 2, as in the
  // paper's section 2), and its norm is the distance of X from the line.
  Eigen::Vector3d Residual(const Eigen::Vector3d& point) const { return point.cross(direction) - moment; }
  // d Residual / d X (3x3): -Hat(d), since X x d = -d x X. Independent of X.
  Eigen::Matrix3d J_residual_point() const { return -Hat(direction); }
  // Distance of `point` from the line (metres).
  double Distance(const Eigen::Vector3d& point) const { return Residual(point).norm(); }
  // The point of the line closest to the origin of its frame: d x m.
  Eigen::Vector3d PointClosestToOrigin() const { return direction.cross(moment); }
  // The point of the line closest to `point`.
  Eigen::Vector3d ClosestPoint(const Eigen::Vector3d& point) const;
  // The same line in frame b: d_b = R d, m_b = R m + t x (R d).
  PlueckerLine Transformed(const Rigid3d& b_from_a) const;
};

// A ray in 3-D: origin and unit direction in one frame.
struct Ray3d {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit
  Eigen::Vector3d PointAt(double distance) const { return origin + distance * direction; }
};

// A camera of a rig, always referred to by `name` (DESIGN.md). Plain data; Validate() checks it.
struct Camera {
  std::string name;
  int width = 0;   // image width, pixels
  int height = 0;  // image height, pixels
  double fx = 1.0, fy = 1.0;  // focal lengths, pixels
  double cx = 0.0, cy = 0.0;  // principal point, pixels (pixel-centre convention above)
  Distortion distortion;
  Rigid3d cam_from_world;

  // Empty when the camera is usable, else the first problem found: empty name, non-positive image
  // size or focal length, non-finite values, or a rotation that is not orthonormal with det +1
  // within `rotation_tolerance` (max-abs entry of R^T R - I, and |det R - 1|).
  std::string Validate(double rotation_tolerance = 1e-6) const;

  // Intrinsics as the 9-vector (fx, fy, cx, cy, k1, k2, p1, p2, k3), the column order of
  // J_pixel_intrinsics; and back.
  Vector9d IntrinsicsVector() const;
  void SetIntrinsicsVector(const Vector9d& intrinsics);

  // Camera centre in the world frame, -R^T t (metres).
  Eigen::Vector3d CentreInWorld() const {
    return -(cam_from_world.rotation.transpose() * cam_from_world.translation);
  }

  // Whether `pixel` lies inside the image, at least `margin` pixels from its border (the border of
  // the covered area [-0.5, w - 0.5] x [-0.5, h - 0.5]).
  bool InImage(const Eigen::Vector2d& pixel, double margin = 0.0) const {
    return pixel.x() >= -0.5 + margin && pixel.x() <= width - 0.5 - margin && pixel.y() >= -0.5 + margin &&
           pixel.y() <= height - 0.5 - margin;
  }

  // Pixel of a point in the camera frame (metres). Returns false, sets *pixel to NaN and zeroes the
  // requested Jacobians when the point is not in front of the camera (Z_cam <= 0): such points have
  // no image. Jacobians (optional, nullptr to skip):
  //   J_pixel_point_cam   2x3, d pixel / d point_in_cam (pixels per metre)
  //   J_pixel_intrinsics  2x9, d pixel / d (fx, fy, cx, cy, k1, k2, p1, p2, k3)
  // Note: a point in front of the camera but at a large angle (beyond the distortion's fold) still
  // projects, possibly into the image; check its normalised radius if such points can occur.
  bool ProjectPointInCam(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel,
                         Matrix23d* J_pixel_point_cam = nullptr, Matrix29d* J_pixel_intrinsics = nullptr) const;

  // Pixel of a point in the world frame (metres); false as above when it is behind the camera.
  // Jacobians (optional):
  //   J_pixel_point_world  2x3, d pixel / d point_in_world = J_pixel_point_cam R
  //   J_pixel_twist        2x6, d pixel / d xi for cam_from_world <- ExpSE3(xi) cam_from_world, xi =
  //                        (omega, v) in the camera frame: J_pixel_point_cam [-Hat(X_cam), I]
  //   J_pixel_intrinsics   2x9 as above
  bool Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel,
               Matrix23d* J_pixel_point_world = nullptr, Matrix26d* J_pixel_twist = nullptr,
               Matrix29d* J_pixel_intrinsics = nullptr) const;

  // Distorted normalised coordinates of a pixel: ((u - cx) / fx, (v - cy) / fy).
  Eigen::Vector2d PixelToDistortedNormalized(const Eigen::Vector2d& pixel) const {
    return Eigen::Vector2d((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  }
  // Undistorted normalised point (x, y) of a pixel, i.e. the ray (x, y, 1) in the camera frame.
  UndistortResult PixelToNormalized(const Eigen::Vector2d& pixel, const UndistortOptions& options = {}) const {
    return Undistort(distortion, PixelToDistortedNormalized(pixel), options);
  }

  // The viewing ray of a pixel in the world frame: origin = camera centre, unit direction
  // R^T (x, y, 1) / |(x, y, 1)|. Returns the undistortion's status; *ray is written whatever the
  // status (check it: only kConverged gives the physical ray).
  UndistortStatus PixelToRay(const Eigen::Vector2d& pixel, Ray3d* ray_in_world,
                             const UndistortOptions& options = {}) const;
  // The viewing ray of a pixel as a world-frame Pluecker line (unit direction, moment c x d). The
  // tracker's constraint for a contour correspondence is line.Residual(X_world) = 0.
  UndistortStatus PixelToPlueckerLine(const Eigen::Vector2d& pixel, PlueckerLine* line_in_world,
                                      const UndistortOptions& options = {}) const;
};

// ---------------------------------------------------------------------------------------------------
// Inline implementation of the projection (hot path).

inline bool Camera::ProjectPointInCam(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel,
                                      Matrix23d* J_pixel_point_cam, Matrix29d* J_pixel_intrinsics) const {
  const double z = point_in_cam.z();
  if (!(z > 0.0)) {  // also catches NaN
    pixel->setConstant(std::numeric_limits<double>::quiet_NaN());
    if (J_pixel_point_cam != nullptr) J_pixel_point_cam->setZero();
    if (J_pixel_intrinsics != nullptr) J_pixel_intrinsics->setZero();
    return false;
  }
  const double inv_z = 1.0 / z;
  const Eigen::Vector2d normalized(point_in_cam.x() * inv_z, point_in_cam.y() * inv_z);
  Eigen::Matrix2d J_distorted_normalized;
  const Eigen::Vector2d distorted =
      Distort(distortion, normalized, J_pixel_point_cam != nullptr ? &J_distorted_normalized : nullptr);
  *pixel << fx * distorted.x() + cx, fy * distorted.y() + cy;

  if (J_pixel_point_cam != nullptr) {
    // d normalised / d X_cam = [[1/z, 0, -x/z], [0, 1/z, -y/z]]; pixel = diag(fx, fy) distorted + c.
    Matrix23d J_normalized_point;
    J_normalized_point << inv_z, 0.0, -normalized.x() * inv_z, 0.0, inv_z, -normalized.y() * inv_z;
    J_pixel_point_cam->row(0) = fx * (J_distorted_normalized.row(0) * J_normalized_point);
    J_pixel_point_cam->row(1) = fy * (J_distorted_normalized.row(1) * J_normalized_point);
  }
  if (J_pixel_intrinsics != nullptr) {
    const double x = normalized.x(), y = normalized.y();
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2, xy2 = 2.0 * x * y;
    Matrix29d& J = *J_pixel_intrinsics;
    // Columns: fx, fy, cx, cy, k1, k2, p1, p2, k3.
    J.row(0) << distorted.x(), 0.0, 1.0, 0.0, fx * x * r2, fx * x * r4, fx * xy2, fx * (r2 + 2.0 * x * x),
        fx * x * r6;
    J.row(1) << 0.0, distorted.y(), 0.0, 1.0, fy * y * r2, fy * y * r4, fy * (r2 + 2.0 * y * y), fy * xy2,
        fy * y * r6;
  }
  return true;
}

inline bool Camera::Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel,
                            Matrix23d* J_pixel_point_world, Matrix26d* J_pixel_twist,
                            Matrix29d* J_pixel_intrinsics) const {
  const Eigen::Vector3d point_in_cam = cam_from_world * point_in_world;
  const bool need_point = J_pixel_point_world != nullptr || J_pixel_twist != nullptr;
  Matrix23d J_pixel_point_cam;
  const bool in_front =
      ProjectPointInCam(point_in_cam, pixel, need_point ? &J_pixel_point_cam : nullptr, J_pixel_intrinsics);
  if (J_pixel_point_world != nullptr) {
    if (in_front) {
      J_pixel_point_world->noalias() = J_pixel_point_cam * cam_from_world.rotation;
    } else {
      J_pixel_point_world->setZero();
    }
  }
  if (J_pixel_twist != nullptr) {
    if (in_front) {
      // Left perturbation: X_cam <- exp(xi^) X_cam, d X_cam / d xi = [-Hat(X_cam), I] (core/rigid.h).
      // Row by row, a^T (-Hat(X)) = (Hat(X) a)^T = (X x a)^T: two cross products, no 3x3 product.
      J_pixel_twist->row(0).head<3>() = point_in_cam.cross(J_pixel_point_cam.row(0).transpose()).transpose();
      J_pixel_twist->row(1).head<3>() = point_in_cam.cross(J_pixel_point_cam.row(1).transpose()).transpose();
      J_pixel_twist->rightCols<3>() = J_pixel_point_cam;
    } else {
      J_pixel_twist->setZero();
    }
  }
  return in_front;
}

}  // namespace legtrack
