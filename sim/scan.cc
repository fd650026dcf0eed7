#include "sim/scan.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "core/atomic_file.h"
#include "core/error.h"
#include "model/kinematics.h"
#include "sim/random.h"

namespace legtrack {

std::vector<ScanPoint> SimulateSurfaceScan(const LegModel& model, const Rigid3d& world_from_pelvis,
                                           const ScanOptions& options, std::uint64_t random_seed) {
  LegPose pose = model.StandingPose();
  pose.world_from_pelvis = world_from_pelvis;
  LegState state(model);
  UpdateKinematics(model, pose, &state);
  PoseVertices(model, &state);
  const std::vector<Eigen::Vector3d>& v = state.vertices_in_world();
  const auto& triangles = model.triangles();
  std::vector<double> cumulative(triangles.size());
  double total = 0.0;
  for (size_t t = 0; t < triangles.size(); ++t) {
    total += 0.5 * (v[triangles[t][1]] - v[triangles[t][0]]).cross(v[triangles[t][2]] - v[triangles[t][0]]).norm();
    cumulative[t] = total;
  }
  SeededRandom random(DeriveSeed(random_seed, "scan", kEveryFrame, 1));
  const double cos_limit = std::cos(M_PI / 3.0);  // normals more than 60 degrees below horizontal: unseen
  std::vector<ScanPoint> points;
  points.reserve(options.num_points);
  for (int i = 0; i < options.num_points; ++i) {
    const double u = random.Uniform(0.0, total);
    const size_t t = std::min(triangles.size() - 1,
                              static_cast<size_t>(std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin()));
    double a = random.Uniform01(), b = random.Uniform01();
    if (a + b > 1.0) {
      a = 1.0 - a;
      b = 1.0 - b;
    }
    const Eigen::Vector3d& p0 = v[triangles[t][0]];
    const Eigen::Vector3d& p1 = v[triangles[t][1]];
    const Eigen::Vector3d& p2 = v[triangles[t][2]];
    ScanPoint point;
    point.normal = (p1 - p0).cross(p2 - p0).normalized();
    point.segment = triangles[t].segment;
    point.position = p0 + a * (p1 - p0) + b * (p2 - p0);
    for (int axis = 0; axis < 3; ++axis) point.position[axis] += random.Normal(0.0, options.noise_sd);
    if (point.normal.z() < -cos_limit) continue;
    points.push_back(point);
  }
  return points;
}

void WriteScanPly(const std::filesystem::path& path, const std::vector<ScanPoint>& points) {
  // Written here, not through PCL: PCL's writer does not check its stream, so a full disk left a
  // truncated scan under a valid header. AtomicFileWriter checks that every byte reached the file.
  static_assert(std::endian::native == std::endian::little, "the PLY file is binary_little_endian");
  std::string bytes = "ply\nformat binary_little_endian 1.0\ncomment legtrack simulated surface scan: metres, "
                      "intensity = leg model segment index\nelement vertex " + std::to_string(points.size()) + "\n";
  for (const char* name : {"x", "y", "z", "intensity", "normal_x", "normal_y", "normal_z", "curvature"}) {
    bytes += std::string("property float ") + name + "\n";
  }
  bytes += "end_header\n";
  bytes.reserve(bytes.size() + points.size() * 8 * sizeof(float));
  for (const ScanPoint& point : points) {
    const float values[8] = {static_cast<float>(point.position.x()), static_cast<float>(point.position.y()),
                             static_cast<float>(point.position.z()), static_cast<float>(point.segment),
                             static_cast<float>(point.normal.x()),   static_cast<float>(point.normal.y()),
                             static_cast<float>(point.normal.z()),   0.0f};
    bytes.append(reinterpret_cast<const char*>(values), sizeof(values));
  }
  WriteFileAtomically(path, bytes);
}

}  // namespace legtrack
