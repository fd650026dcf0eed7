// A simulated 3-D surface scan of the subject (what a structured-light body scanner gives in a lab):
// points on the leg model's surface in the standing pose, with normals and noise, written as PLY.
//
// Model: points are drawn area-uniformly on the surface triangles of the posed model (legs and
// pelvis; the scan is cropped at the waist like a lower-body scan), each displaced by Normal(0,
// noise_sd) per coordinate. Points a scanner cannot see from the side are left out: those whose
// surface normal points down more than 60 degrees (soles on the floor, the crotch). Where segments
// overlap at the joints, points of one segment inside another remain (a real scan has none there:
// fitters should use a robust loss). Seeded: the same seed gives the same points.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/rigid.h"
#include "model/leg_model.h"
#include "sim/scenario.h"

namespace legtrack {

struct ScanPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world frame, metres
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // unit, outward (of the noise-free surface)
  int segment = 0;                                     // leg model segment index
};

// The scan of `model` standing at world_from_pelvis (StandingPose's rotation and height, any floor
// position). Returns about options.num_points points (fewer by the left-out fraction).
std::vector<ScanPoint> SimulateSurfaceScan(const LegModel& model, const Rigid3d& world_from_pelvis,
                                           const ScanOptions& options, std::uint64_t random_seed);

// Binary little-endian PLY of pcl::PointXYZINormal (float x y z, intensity = the segment index,
// normal_x normal_y normal_z, curvature 0; PCL reads it as that point type), written atomically.
// InputError naming the path when it cannot be written whole (a full disk included).
void WriteScanPly(const std::filesystem::path& path, const std::vector<ScanPoint>& points);

}  // namespace legtrack
