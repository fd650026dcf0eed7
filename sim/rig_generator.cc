#include "sim/rig_generator.h"

#include <cmath>
#include <set>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "sim/random.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::uint64_t kStreamRigPerturbation = 0x726967;  // "rig"

std::string Bad(const std::string& option, double value, const std::string& rule) {
  return "ring rig option '" + option + "' = " + FormatDouble(value) + ": " + rule;
}
// Whole numbers in full (FormatDouble would write 100000 as 1e+05).
std::string Bad(const std::string& option, int value, const std::string& rule) {
  return "ring rig option '" + option + "' = " + std::to_string(value) + ": " + rule;
}

// cam_from_world rotation of a camera at `centre` looking at `target`, x to the right of the image
// and y down, with the world's z up in the image (no roll).
Eigen::Matrix3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

// Largest undistorted normalised radius of the image's corners (its field of view), or a generous
// bound from the distorted radius where undistortion fails.
double FieldOfViewRadius(const Camera& camera) {
  double radius = 0.0;
  const double w = camera.width - 0.5, h = camera.height - 0.5;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w, -0.5), Eigen::Vector2d(-0.5, h), Eigen::Vector2d(w, h)}) {
    const UndistortResult result = camera.PixelToNormalized(corner);
    radius = std::max(radius, result.IsUsable() ? result.normalized.norm()
                                                : 1.5 * camera.PixelToDistortedNormalized(corner).norm());
  }
  return radius;
}

// Slab test: does the ray hit the box at a distance >= 0?
bool RayHitsBox(const Ray3d& ray, const Eigen::AlignedBox3d& box) {
  double t_min = 0.0, t_max = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    const double o = ray.origin(axis), d = ray.direction(axis);
    if (std::abs(d) < 1e-300) {
      if (o < box.min()(axis) || o > box.max()(axis)) return false;
      continue;
    }
    double t0 = (box.min()(axis) - o) / d, t1 = (box.max()(axis) - o) / d;
    if (t0 > t1) std::swap(t0, t1);
    t_min = std::max(t_min, t0);
    t_max = std::min(t_max, t1);
    if (t_min > t_max) return false;
  }
  return true;
}

}  // namespace

void RingRigOptions::Validate(const std::string& where) const {
  const std::string problem = Problem();
  if (!problem.empty()) ThrowInputError(where, problem, "Correct the ring rig options (sim/rig_generator.h names each rule)");
}

std::string RingRigOptions::Problem() const {
  if (num_cameras < 1) return Bad("num_cameras", num_cameras, "must be >= 1");
  if (num_cameras > 64) return Bad("num_cameras", num_cameras, "must be at most 64");
  if (!(radius > 0.0) || !std::isfinite(radius)) return Bad("radius", radius, "must be a finite distance > 0 m");
  if (!(height > 0.0) || !std::isfinite(height)) {
    return Bad("height", height, "must be > 0 m: the cameras stand above the floor (z = 0)");
  }
  if (!ring_centre.allFinite()) return "ring rig option 'ring_centre' must be finite";
  if (!target.allFinite()) return "ring rig option 'target' must be finite";
  if (target.z() < 0.0) return Bad("target.z", target.z(), "must be >= 0 m: the target is above the floor");
  if (!std::isfinite(first_azimuth)) return Bad("first_azimuth", first_azimuth, "must be finite (radians)");
  if (image_width < 16 || image_width > 8192) return Bad("image_width", image_width, "must be in [16, 8192] px (e.g. 640 or 1280)");
  if (image_height < 16 || image_height > 8192) return Bad("image_height", image_height, "must be in [16, 8192] px (e.g. 480 or 1024)");
  if (!(vertical_fov > 0.0 && vertical_fov < 2.6)) {
    return Bad("vertical_fov", vertical_fov, "must be in (0, 2.6) radians (0.698 = 40 degrees)");
  }
  for (double v : {distortion.k1, distortion.k2, distortion.p1, distortion.p2, distortion.k3}) {
    if (!std::isfinite(v)) return "ring rig option 'distortion' must be finite";
  }
  const struct {
    const char* name;
    double value;
  } sigmas[] = {{"position_sigma", position_sigma},
                {"angle_sigma", angle_sigma},
                {"focal_sigma", focal_sigma},
                {"principal_point_sigma", principal_point_sigma},
                {"distortion_sigma", distortion_sigma}};
  for (const auto& sigma : sigmas) {
    if (!(sigma.value >= 0.0) || !std::isfinite(sigma.value)) return Bad(sigma.name, sigma.value, "must be >= 0");
  }
  if (!(perturbation_limit > 0.0) || !std::isfinite(perturbation_limit)) {
    return Bad("perturbation_limit", perturbation_limit, "must be > 0 standard deviations");
  }
  if (focal_sigma * perturbation_limit >= 0.5) {
    return Bad("focal_sigma", focal_sigma, "times perturbation_limit must stay below 0.5 (relative focal change)");
  }
  // Every camera must be able to look at the target without looking straight down or up.
  const Eigen::Vector2d to_target = target.head<2>() - ring_centre;
  if (to_target.norm() > 0.9 * radius) {
    return "ring rig option 'target' lies " + FormatDouble(to_target.norm()) + " m from the ring centre: it must be "
           "well inside the ring of radius " + FormatDouble(radius) + " m";
  }
  // The lens model must not fold back within the image (with some margin for the perturbations):
  // the radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) must be increasing up to the corner radius.
  const double f = 0.5 * image_height / std::tan(0.5 * vertical_fov);
  const double corner_radius = 1.2 * std::hypot(0.5 * image_width, 0.5 * image_height) / f;
  for (int i = 1; i <= 100; ++i) {
    const double r2 = std::pow(corner_radius * i / 100.0, 2);
    const double slope = 1.0 + r2 * (3.0 * distortion.k1 + r2 * (5.0 * distortion.k2 + r2 * 7.0 * distortion.k3));
    if (!(slope > 0.0)) {
      return "ring rig option 'distortion': the lens model folds back within the image (at normalised radius " +
             FormatDouble(std::sqrt(r2)) + "); use milder coefficients or a narrower vertical_fov";
    }
  }
  if (!camera_names.empty()) {
    if (static_cast<int>(camera_names.size()) != num_cameras) {
      return "ring rig option 'camera_names' has " + CountOf(camera_names.size(), "name") + " for " +
             CountOf(num_cameras, "camera");
    }
    std::set<std::string> seen;
    for (const std::string& name : camera_names) {
      if (name.empty() || name.find('/') != std::string::npos || name.find('\\') != std::string::npos) {
        return "ring rig option 'camera_names': '" + name + "' is not a folder name";
      }
      if (!seen.insert(name).second) return "ring rig option 'camera_names': '" + name + "' is used twice";
    }
  }
  return "";
}

Rig GenerateRingRig(const RingRigOptions& options) {
  options.Validate("GenerateRingRig");

  Rig rig;
  rig.world.kind = WorldFrameKind::kFloor;
  std::ostringstream description;
  description << "generated ring rig: z up, floor at z = 0; " << CountOf(options.num_cameras, "camera") << " on a ring of radius "
              << FormatDouble(options.radius) << " m at height " << FormatDouble(options.height)
              << " m around (" << FormatDouble(options.ring_centre.x()) << ", "
              << FormatDouble(options.ring_centre.y()) << "), random_seed " << options.random_seed;
  rig.world.description = description.str();

  const double nominal_focal = 0.5 * options.image_height / std::tan(0.5 * options.vertical_fov);
  const double limit = options.perturbation_limit;
  for (int i = 0; i < options.num_cameras; ++i) {
    Camera camera;
    camera.name = options.camera_names.empty() ? "cam" + std::to_string(i + 1) : options.camera_names[i];
    SeededRandom random(DeriveSeed(options.random_seed, camera.name, kEveryFrame, kStreamRigPerturbation));
    const auto perturb = [&](double sigma) { return random.TruncatedNormal(sigma, limit); };

    const double azimuth = options.first_azimuth + 2.0 * kPi * i / options.num_cameras;
    Eigen::Vector3d centre(options.ring_centre.x() + options.radius * std::cos(azimuth),
                           options.ring_centre.y() + options.radius * std::sin(azimuth), options.height);
    for (int axis = 0; axis < 3; ++axis) centre(axis) += perturb(options.position_sigma);
    Eigen::Vector3d rotation_error;
    for (int axis = 0; axis < 3; ++axis) rotation_error(axis) = perturb(options.angle_sigma);
    // The error rotates the camera about its own axes (applied on the camera side).
    const Eigen::Matrix3d R = ExpSO3(rotation_error) * LookAt(centre, options.target);
    camera.cam_from_world = Rigid3d(R, -(R * centre));

    camera.width = options.image_width;
    camera.height = options.image_height;
    camera.fx = camera.fy = nominal_focal * (1.0 + perturb(options.focal_sigma));
    camera.cx = 0.5 * (options.image_width - 1) + perturb(options.principal_point_sigma) * options.image_width;
    camera.cy = 0.5 * (options.image_height - 1) + perturb(options.principal_point_sigma) * options.image_width;
    const Distortion& d = options.distortion;
    camera.distortion = {d.k1 * (1.0 + perturb(options.distortion_sigma)), d.k2 * (1.0 + perturb(options.distortion_sigma)),
                         d.p1 * (1.0 + perturb(options.distortion_sigma)), d.p2 * (1.0 + perturb(options.distortion_sigma)),
                         d.k3 * (1.0 + perturb(options.distortion_sigma))};
    const std::string camera_problem = camera.Validate();
    LEGTRACK_CHECK(camera_problem.empty()) << "generated camera " << camera.name << ": " << camera_problem;
    rig.cameras.push_back(camera);
  }
  return rig;
}

bool CameraSeesBox(const Camera& camera, const Eigen::AlignedBox3d& box) {
  if (box.isEmpty()) return false;
  const Eigen::Vector3d centre = camera.CentreInWorld();
  if (box.contains(centre)) return true;

  // 1. Points of the box's faces that project into the image.
  const double max_radius = 1.01 * FieldOfViewRadius(camera);
  constexpr int kFaceSamples = 17;
  const Eigen::Vector3d lo = box.min(), size = box.sizes();
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      for (int i = 0; i < kFaceSamples; ++i) {
        for (int j = 0; j < kFaceSamples; ++j) {
          Eigen::Vector3d point;
          point(axis) = lo(axis) + side * size(axis);
          point(a) = lo(a) + size(a) * i / (kFaceSamples - 1);
          point(b) = lo(b) + size(b) * j / (kFaceSamples - 1);
          const Eigen::Vector3d in_cam = camera.cam_from_world * point;
          if (!(in_cam.z() > 0.0)) continue;
          if (std::hypot(in_cam.x() / in_cam.z(), in_cam.y() / in_cam.z()) > max_radius) continue;
          Eigen::Vector2d pixel;
          if (camera.ProjectPointInCam(in_cam, &pixel) && camera.InImage(pixel)) return true;
        }
      }
    }
  }
  // 2. Pixel rays that hit the box (a box larger than the view).
  constexpr int kRaySamples = 9;
  for (int i = 0; i < kRaySamples; ++i) {
    for (int j = 0; j < kRaySamples; ++j) {
      const Eigen::Vector2d pixel(-0.5 + camera.width * i / (kRaySamples - 1.0),
                                  -0.5 + camera.height * j / (kRaySamples - 1.0));
      Ray3d ray;
      if (camera.PixelToRay(pixel, &ray) != UndistortStatus::kConverged) continue;
      if (RayHitsBox(ray, box)) return true;
    }
  }
  return false;
}

std::vector<std::string> CamerasNotSeeing(const Rig& rig, const Eigen::AlignedBox3d& box) {
  std::vector<std::string> names;
  for (const Camera& camera : rig.cameras) {
    if (!CameraSeesBox(camera, box)) names.push_back(camera.name);
  }
  return names;
}

}  // namespace legtrack
