// A 3-D surface scan as a point cloud, read through PCL (PCL stays inside the .cc files).
//
// Accepted files: PLY (a point cloud, or a mesh: its vertices are the points) and PCD, ASCII or
// binary, with float or double x, y, z and optional normal_x, normal_y, normal_z. Normals come from
// the file when it has them; a mesh without them gets the area-weighted normals of its faces; a cloud
// without them gets normals estimated by PCL (NormalEstimation over the nearest
// `normal_neighbours` points). Points whose normal is not finite keep a zero normal (the fit then
// matches them without the normal check).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace legtrack {

struct ScanCloud {
  std::vector<Eigen::Vector3d> points;   // in the file's frame and unit
  std::vector<Eigen::Vector3d> normals;  // one per point (unit or zero; the sign is free)
  std::string source;                    // the file (or the caller's name) for messages
  std::string normals_from = "file";     // "file", "faces", "estimated"
};

struct ScanReadOptions {
  // Neighbours for the normals of a cloud without them, >= 3.
  int normal_neighbours = 16;
};

// Reads a scan. InputError naming the file for a missing or unreadable file, an unknown extension
// (.ply and .pcd are read), no x, y, z fields, no points, or a point with a coordinate that is not
// finite (its index and value).
ScanCloud ReadScanCloud(const std::filesystem::path& path, const ScanReadOptions& options = {});

// Normals estimated by PCL for `points` (the same as a cloud file without normals gets).
std::vector<Eigen::Vector3d> EstimateScanNormals(const std::vector<Eigen::Vector3d>& points, int neighbours = 16);

}  // namespace legtrack
