// PCL reads the file and estimates normals; only this file and scan_fit*.cc include PCL.
#include "model/scan_cloud.h"

#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <cstring>
#include <mutex>

#include "core/csv.h"
#include "core/error.h"
#include "core/text.h"

namespace legtrack {
namespace {

void QuietPcl() {
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ERROR); });
}

const pcl::PCLPointField* FindField(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const auto& f : cloud.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

// Field `f` of point i as double; false for a type other than float or double.
bool ReadCoordinate(const pcl::PCLPointCloud2& cloud, const pcl::PCLPointField& f, size_t i, double* value) {
  const uint8_t* p = cloud.data.data() + i * cloud.point_step + f.offset;
  if (f.datatype == pcl::PCLPointField::FLOAT32) {
    float v;
    std::memcpy(&v, p, sizeof v);
    *value = v;
    return true;
  }
  if (f.datatype == pcl::PCLPointField::FLOAT64) {
    std::memcpy(value, p, sizeof(double));
    return true;
  }
  return false;
}

// Reads three fields per point into `out`; false when a field is missing.
bool ReadTriples(const pcl::PCLPointCloud2& cloud, const char* const names[3], const std::string& where,
                 std::vector<Eigen::Vector3d>* out) {
  const pcl::PCLPointField* f[3] = {FindField(cloud, names[0]), FindField(cloud, names[1]), FindField(cloud, names[2])};
  if (!f[0] || !f[1] || !f[2]) return false;
  const size_t n = static_cast<size_t>(cloud.width) * cloud.height;
  out->resize(n);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      if (!ReadCoordinate(cloud, *f[c], i, &(*out)[i][c])) {
        ThrowInputError(where, std::string("the field '") + names[c] + "' is neither float nor double",
                        "Save the scan with float coordinates");
      }
    }
  }
  return true;
}

// Area-weighted vertex normals of a mesh's faces (polygons fanned into triangles).
std::vector<Eigen::Vector3d> FaceNormals(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<pcl::Vertices>& polygons, const std::string& where) {
  std::vector<Eigen::Vector3d> normals(points.size(), Eigen::Vector3d::Zero());
  for (size_t t = 0; t < polygons.size(); ++t) {
    const auto& v = polygons[t].vertices;
    for (const auto index : v) {
      if (index >= points.size()) {
        ThrowInputError(where, "face " + std::to_string(t) + " uses vertex " + std::to_string(index) + " of " +
                                   std::to_string(points.size()));
      }
    }
    for (size_t k = 2; k < v.size(); ++k) {
      const Eigen::Vector3d n = (points[v[k - 1]] - points[v[0]]).cross(points[v[k]] - points[v[0]]);
      normals[v[0]] += n;
      normals[v[k - 1]] += n;
      normals[v[k]] += n;
    }
  }
  for (auto& n : normals) {
    const double norm = n.norm();
    n = norm > 0.0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::Zero();
  }
  return normals;
}

void CheckFinite(const ScanCloud& scan) {
  if (scan.points.empty()) ThrowInputError(scan.source, "the scan has no points", "Check that the file holds the scan");
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const Eigen::Vector3d& p = scan.points[i];
    if (!p.allFinite()) {
      ThrowInputError(scan.source,
                      "point " + std::to_string(i) + " has a coordinate that is not finite (" + FormatDouble(p.x()) +
                          ", " + FormatDouble(p.y()) + ", " + FormatDouble(p.z()) + ")",
                      "Remove the invalid points (PCL: removeNaNFromPointCloud) and save the scan again");
    }
  }
}

}  // namespace

std::vector<Eigen::Vector3d> EstimateScanNormals(const std::vector<Eigen::Vector3d>& points, int neighbours) {
  QuietPcl();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) (*cloud)[i].getVector3fMap() = points[i].cast<float>();
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> estimation;
  estimation.setInputCloud(cloud);
  estimation.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  estimation.setKSearch(neighbours);
  pcl::PointCloud<pcl::Normal> normals;
  estimation.compute(normals);
  std::vector<Eigen::Vector3d> out(points.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d n = normals[i].getNormalVector3fMap().cast<double>();
    if (n.allFinite() && n.norm() > 0.5) out[i] = n.normalized();
  }
  return out;
}

ScanCloud ReadScanCloud(const std::filesystem::path& path, const ScanReadOptions& options) {
  QuietPcl();
  ScanCloud scan;
  scan.source = path.string();
  if (options.normal_neighbours < 3) {
    ThrowInputError("ScanReadOptions.normal_neighbours = " + std::to_string(options.normal_neighbours), "must be >= 3");
  }
  if (!std::filesystem::is_regular_file(path)) ThrowInputError(scan.source, "no such scan file", "Check the path");
  const std::string ext = Lower(path.extension().string());
  pcl::PolygonMesh mesh;
  if (ext == ".ply") {
    if (pcl::io::loadPLYFile(path.string(), mesh) < 0) {
      ThrowInputError(scan.source, "cannot read as a PLY point cloud or mesh", "Open it in MeshLab or CloudCompare to check it");
    }
  } else if (ext == ".pcd") {
    if (pcl::io::loadPCDFile(path.string(), mesh.cloud) < 0) {
      ThrowInputError(scan.source, "cannot read as a PCD point cloud", "Open it in CloudCompare to check it");
    }
  } else {
    ThrowInputError(scan.source, "unknown scan format '" + path.extension().string() + "'",
                    "Give a .ply (point cloud or mesh) or a .pcd file");
  }
  static const char* const kXyz[3] = {"x", "y", "z"};
  static const char* const kNormal[3] = {"normal_x", "normal_y", "normal_z"};
  if (!ReadTriples(mesh.cloud, kXyz, scan.source, &scan.points)) {
    ThrowInputError(scan.source, "the points have no x, y, z fields", "Save the scan as a point cloud with x, y, z");
  }
  CheckFinite(scan);
  if (ReadTriples(mesh.cloud, kNormal, scan.source, &scan.normals)) {
    for (auto& n : scan.normals) {
      const double norm = n.norm();
      n = std::isfinite(norm) && norm > 0.5 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::Zero();
    }
    scan.normals_from = "file";
  } else if (!mesh.polygons.empty()) {
    scan.normals = FaceNormals(scan.points, mesh.polygons, scan.source);
    scan.normals_from = "faces";
  } else {
    scan.normals = EstimateScanNormals(scan.points, options.normal_neighbours);
    scan.normals_from = "estimated";
  }
  return scan;
}

}  // namespace legtrack
