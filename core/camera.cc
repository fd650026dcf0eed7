#include "core/camera.h"

#include <algorithm>
#include <sstream>

#include "core/enum_names.h"
#include "core/error.h"

namespace legtrack {

namespace {
constexpr EnumName<UndistortStatus> kUndistortStatusNames[] = {{UndistortStatus::kConverged, "converged"},
                                                               {UndistortStatus::kNotConverged, "not_converged"},
                                                               {UndistortStatus::kBeyondFold, "beyond_fold"}};
}  // namespace

const char* UndistortStatusToString(UndistortStatus status) { return EnumToName(kUndistortStatusNames, status); }

UndistortStatus StringToUndistortStatus(const std::string& name, const std::string& where) {
  return EnumFromName(kUndistortStatusNames, name, where, "undistort status");
}

UndistortResult Undistort(const Distortion& d, const Eigen::Vector2d& distorted_normalized,
                          const UndistortOptions& options) {
  return Undistort(d, distorted_normalized, distorted_normalized, options);
}

UndistortResult Undistort(const Distortion& d, const Eigen::Vector2d& distorted_normalized,
                          const Eigen::Vector2d& start, const UndistortOptions& options) {
  LEGTRACK_CHECK(options.max_iterations >= 1 && options.tolerance > 0.0)
      << "UndistortOptions: max_iterations " << options.max_iterations << ", tolerance " << options.tolerance;
  UndistortResult result;
  result.normalized = distorted_normalized;
  if (!distorted_normalized.allFinite()) return result;  // kNotConverged
  if (d.IsZero()) {
    result.status = UndistortStatus::kConverged;
    return result;
  }

  const Eigen::Vector2d& target = distorted_normalized;
  const double tolerance = options.tolerance * std::max(1.0, target.norm());
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  // Each Newton step halves at most this often before we declare the iteration stalled; 2^-40 of a
  // step is far below any useful progress.
  constexpr int kMaxHalvings = 40;

  // The usual start is x_d itself: distortion is a perturbation of the identity.
  Eigen::Vector2d x = start.allFinite() ? start : target;
  Eigen::Matrix2d J;
  Eigen::Vector2d F = Distort(d, x, &J) - target;
  double f = F.norm();
  bool converged = f <= tolerance;
  while (!converged && result.iterations < options.max_iterations) {
    const double det = J.determinant();
    if (!(std::abs(det) > 0.0) || !std::isfinite(det)) break;  // singular: cannot take a Newton step
    const Eigen::Vector2d step = -(J.inverse() * F);
    if (step.norm() <= 4.0 * kEps * (1.0 + x.norm())) {
      // The full step is below the rounding level of x: the best double-precision answer.
      converged = true;
      break;
    }
    double t = 1.0;
    bool accepted = false;
    for (int h = 0; h <= kMaxHalvings; ++h, t *= 0.5) {
      const Eigen::Vector2d x_new = x + t * step;
      Eigen::Matrix2d J_new;
      const Eigen::Vector2d F_new = Distort(d, x_new, &J_new) - target;
      const double f_new = F_new.norm();
      if (f_new < f) {  // false for NaN
        x = x_new;
        J = J_new;
        F = F_new;
        f = f_new;
        accepted = true;
        break;
      }
    }
    ++result.iterations;
    if (!accepted) {
      // Stalled: either rounding noise at the solution or no solution nearby.
      converged = f <= 64.0 * kEps * std::max(1.0, target.norm());
      break;
    }
    converged = f <= tolerance;
  }

  result.normalized = x;
  result.residual = f;
  if (!converged) {
    result.status = UndistortStatus::kNotConverged;
  } else {
    // J is symmetric (camera.h, Distort); on the physical branch it is positive definite like J = I at
    // the centre. Past the fold one eigenvalue turns negative; on the mirrored branch both do (there
    // det J > 0 again, so the determinant alone does not tell).
    const bool positive_definite = J(0, 0) > 0.0 && J.determinant() > 0.0;
    result.status = positive_definite ? UndistortStatus::kConverged : UndistortStatus::kBeyondFold;
  }
  return result;
}

PlueckerLine PlueckerLine::FromPointAndDirection(const Eigen::Vector3d& point, const Eigen::Vector3d& direction) {
  const double length = direction.norm();
  LEGTRACK_CHECK(length > 0.0 && std::isfinite(length)) << "Pluecker line needs a non-zero finite direction";
  PlueckerLine line;
  line.direction = direction / length;
  line.moment = point.cross(line.direction);
  return line;
}

PlueckerLine PlueckerLine::FromTwoPoints(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  return FromPointAndDirection(from, to - from);
}

Eigen::Vector3d PlueckerLine::ClosestPoint(const Eigen::Vector3d& point) const {
  const Eigen::Vector3d base = PointClosestToOrigin();
  return base + direction.dot(point - base) * direction;
}

PlueckerLine PlueckerLine::Transformed(const Rigid3d& b_from_a) const {
  PlueckerLine line;
  line.direction = b_from_a.rotation * direction;
  line.moment = b_from_a.rotation * moment + b_from_a.translation.cross(line.direction);
  return line;
}

std::string Camera::Validate(double rotation_tolerance) const {
  std::ostringstream problem;
  if (name.empty()) return "the camera has no name";
  if (width <= 0 || height <= 0) {
    problem << "image size must be positive, got " << width << " x " << height;
    return problem.str();
  }
  if (!(fx > 0.0) || !(fy > 0.0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    problem << "focal lengths must be positive and finite, got fx = " << fx << ", fy = " << fy;
    return problem.str();
  }
  if (!std::isfinite(cx) || !std::isfinite(cy) || !distortion.ToVector().allFinite()) {
    return "principal point and distortion must be finite";
  }
  const Eigen::Matrix3d& R = cam_from_world.rotation;
  if (!R.allFinite() || !cam_from_world.translation.allFinite()) return "R and t must be finite";
  const double orthogonality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (orthogonality > rotation_tolerance || std::abs(det - 1.0) > rotation_tolerance) {
    problem << "R must be a rotation (orthonormal, det +1) within " << rotation_tolerance
            << ", got max |R^T R - I| = " << orthogonality << ", det = " << det;
    return problem.str();
  }
  return "";
}

Vector9d Camera::IntrinsicsVector() const {
  Vector9d v;
  v << fx, fy, cx, cy, distortion.k1, distortion.k2, distortion.p1, distortion.p2, distortion.k3;
  return v;
}

void Camera::SetIntrinsicsVector(const Vector9d& v) {
  fx = v(0);
  fy = v(1);
  cx = v(2);
  cy = v(3);
  distortion = Distortion{v(4), v(5), v(6), v(7), v(8)};
}

UndistortStatus Camera::PixelToRay(const Eigen::Vector2d& pixel, Ray3d* ray_in_world,
                                   const UndistortOptions& options) const {
  const UndistortResult undistorted = PixelToNormalized(pixel, options);
  const Eigen::Vector3d direction_in_cam =
      Eigen::Vector3d(undistorted.normalized.x(), undistorted.normalized.y(), 1.0).normalized();
  ray_in_world->origin = CentreInWorld();
  ray_in_world->direction = cam_from_world.rotation.transpose() * direction_in_cam;
  return undistorted.status;
}

UndistortStatus Camera::PixelToPlueckerLine(const Eigen::Vector2d& pixel, PlueckerLine* line_in_world,
                                            const UndistortOptions& options) const {
  Ray3d ray;
  const UndistortStatus status = PixelToRay(pixel, &ray, options);
  line_in_world->direction = ray.direction;  // unit already
  line_in_world->moment = ray.origin.cross(ray.direction);
  return status;
}

}  // namespace legtrack
