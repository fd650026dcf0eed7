#include "sim/scan.h"

#include <pcl/console/print.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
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
    point.segment = model.vertex_segment()[triangles[t][0]];
    point.position = p0 + a * (p1 - p0) + b * (p2 - p0);
    for (int axis = 0; axis < 3; ++axis) point.position[axis] += random.Normal(0.0, options.noise_sd);
    if (point.normal.z() < -cos_limit) continue;
    points.push_back(point);
  }
  return points;
}

void WriteScanPly(const std::filesystem::path& path, const std::vector<ScanPoint>& points) {
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  pcl::PointCloud<pcl::PointXYZINormal> cloud;
  cloud.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    cloud[i].getVector3fMap() = points[i].position.cast<float>();
    cloud[i].getNormalVector3fMap() = points[i].normal.cast<float>();
    cloud[i].intensity = static_cast<float>(points[i].segment);
    cloud[i].curvature = 0.0f;
  }
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  AtomicFileWriter writer(path, /*binary=*/true);
  const int status = pcl::io::savePLYFileBinary(writer.temporary_path().string(), cloud);
  if (status != 0) ThrowInputError(path.string(), "cannot write the scan PLY (PCL status " + std::to_string(status) + ")");
  writer.Commit();
}

}  // namespace legtrack
