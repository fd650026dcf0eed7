// The scan's units, axes and floor (model/scan_fit.h): detection, conversion, cropping.
#include <pcl/ModelCoefficients.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/csv.h"
#include "core/error.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "model/scan_fit_internal.h"

namespace legtrack::internal {
namespace {

// A scan's height over the model's is plausible as a standing subject in this range (a child on an
// adult's model to a tall adult on a child's).
constexpr double kMinHeightRatio = 0.55;
constexpr double kMaxHeightRatio = 1.8;
// The largest extent over the model's height, in metres, for the unit detection.
constexpr double kMinUnitRatio = 0.4;
constexpr double kMaxUnitRatio = 2.5;
// Floor search: the slab above the lowest point searched, and the horizontal distance from the body
// that makes a plane point open floor.
constexpr double kFloorSlab = 0.15;
constexpr double kOpenFloorDistance = 0.12;
constexpr double kFootprintAbove = 0.03;

// Robust extent along each axis: between the 0.1 and 99.9 percentiles.
Eigen::Vector3d Extents(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* low = nullptr) {
  Eigen::Vector3d extent, lo;
  std::vector<double> values(points.size());
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < points.size(); ++i) values[i] = points[i][a];
    const size_t k_lo = static_cast<size_t>(0.001 * (values.size() - 1));
    const size_t k_hi = values.size() - 1 - k_lo;
    std::nth_element(values.begin(), values.begin() + k_lo, values.end());
    lo[a] = values[k_lo];
    std::nth_element(values.begin(), values.begin() + k_hi, values.end());
    extent[a] = values[k_hi] - lo[a];
  }
  if (low) *low = lo;
  return extent;
}

const char* AxisName(int a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

ScanUnits DetectUnits(const Eigen::Vector3d& extent, double model_height, const ScanCloud& scan,
                      const ScanFitOptions& options) {
  int axis = 0;
  const double largest = extent.maxCoeff(&axis);
  const std::string seen = "its largest extent is " + FormatFixed(largest, largest >= 10.0 ? 1 : 3) + " (along " + AxisName(axis) +
                           ") against the model's height of " + FormatFixed(model_height, 3) + " m";
  for (ScanUnits units : {ScanUnits::kMetre, ScanUnits::kCentimetre, ScanUnits::kMillimetre}) {
    const double ratio = largest * MetresPerUnit(units) / model_height;
    if (ratio < kMinUnitRatio || ratio > kMaxUnitRatio) continue;
    if (units != options.scan_units) {
      ThrowInputError(scan.source,
                      "the scan looks like " + ScanUnitsToString(units) + ", not " + ScanUnitsToString(options.scan_units) +
                          ": " + seen,
                      "Set scan_units: " + ScanUnitsToString(units) + " to convert it (or check the model)");
    }
    return units;
  }
  ThrowInputError(scan.source, "the scan is not the size of a lower body in m, cm or mm: " + seen,
                  "Check that the file is the subject's scan and the model is the subject's");
}

void CheckUpAxis(const std::vector<Eigen::Vector3d>& file_points_m, const Eigen::Vector3d& world_extent,
                 double model_height, const ScanCloud& scan, const ScanFitOptions& options) {
  const double ratio = world_extent.z() / model_height;
  if (ratio >= kMinHeightRatio && ratio <= kMaxHeightRatio) return;
  const Eigen::Vector3d file_extent = Extents(file_points_m);
  int best = -1;
  for (int a = 0; a < 3; ++a) {
    const double r = file_extent[a] / model_height;
    if (r >= kMinHeightRatio && r <= kMaxHeightRatio && (best < 0 || file_extent[a] > file_extent[best])) best = a;
  }
  const std::string seen = "the extent along its up axis " + ScanUpAxisToString(options.scan_up_axis) + " is " +
                           FormatFixed(world_extent.z(), 3) + " m against the model's height of " +
                           FormatFixed(model_height, 3) + " m (extents x, y, z: " + FormatFixed(file_extent.x(), 3) +
                           ", " + FormatFixed(file_extent.y(), 3) + ", " + FormatFixed(file_extent.z(), 3) + " m)";
  if (best >= 0) {
    ThrowInputError(scan.source, "the scan's up axis looks like " + std::string(AxisName(best)) + ", not " +
                                     ScanUpAxisToString(options.scan_up_axis) + ": " + seen,
                    "Set scan_up_axis: " + std::string(AxisName(best)) + " to turn it");
  }
  ThrowInputError(scan.source, "no axis of the scan has the extent of a standing subject: " + seen,
                  "Check that the scan shows the subject standing, and that the model is the subject's");
}

// Finds and marks the floor (see ScanFitOptions); returns the number of points marked.
int CropFloor(const ScanFitOptions& options, PreparedScan* scan) {
  Eigen::Vector3d low;
  Extents(scan->points, &low);
  pcl::PointCloud<pcl::PointXYZ>::Ptr slab(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : scan->points) {
    if (p.z() < low.z() + kFloorSlab) slab->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  if (slab->size() < static_cast<size_t>(std::max(3, options.min_floor_points))) return 0;
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  sac.setAxis(Eigen::Vector3f::UnitZ());
  sac.setEpsAngle(10.0 * M_PI / 180.0);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(options.floor_distance);
  sac.setMaxIterations(200);
  sac.setInputCloud(slab);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients plane;
  sac.segment(inliers, plane);
  if (plane.values.size() != 4 || inliers.indices.empty()) return 0;
  Eigen::Vector3d n(plane.values[0], plane.values[1], plane.values[2]);
  double d = plane.values[3];
  const double norm = n.norm();
  if (!(norm > 0.0)) return 0;
  n /= norm;
  d /= norm;
  if (n.z() < 0.0) {
    n = -n;
    d = -d;
  }
  // The body's footprint: points clearly above the plane, flattened.
  pcl::PointCloud<pcl::PointXYZ>::Ptr footprint(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : scan->points) {
    const double h = n.dot(p) + d;
    if (h > kFootprintAbove && h < 0.5) footprint->push_back(pcl::PointXYZ(p.x(), p.y(), 0.0f));
  }
  int open = 0;
  if (footprint->empty()) {
    open = static_cast<int>(inliers.indices.size());
  } else {
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(footprint);
    std::vector<int> k(1);
    std::vector<float> d2(1);
    for (int i : inliers.indices) {
      const pcl::PointXYZ q((*slab)[i].x, (*slab)[i].y, 0.0f);
      if (tree.nearestKSearch(q, 1, k, d2) == 1 && d2[0] > kOpenFloorDistance * kOpenFloorDistance) ++open;
    }
  }
  if (open < options.min_floor_points) return 0;
  int count = 0;
  for (size_t i = 0; i < scan->points.size(); ++i) {
    if (n.dot(scan->points[i]) + d <= options.floor_distance) {
      scan->floor[i] = true;
      ++count;
    }
  }
  return count;
}

}  // namespace

double ModelHeight(const LegModel& model) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& v : model.definition().mesh.vertices) {
    lo = std::min(lo, v.z());
    hi = std::max(hi, v.z());
  }
  return hi - lo;
}

PreparedScan PrepareScan(const LegModel& model, const ScanCloud& scan, const ScanFitOptions& options) {
  if (scan.points.size() < 10) {
    ThrowInputError(scan.source, "the scan has " + CountOf(scan.points.size(), "point") + ", too few for a fit",
                    "Give the whole scan of the subject");
  }
  if (!scan.normals.empty() && scan.normals.size() != scan.points.size()) {
    ThrowInputError(scan.source, "has " + CountOf(scan.normals.size(), "normal") + " for " +
                                     CountOf(scan.points.size(), "point"));
  }
  for (size_t i = 0; i < scan.points.size(); ++i) {
    if (!scan.points[i].allFinite()) {
      ThrowInputError(scan.source, "point " + std::to_string(i) + " has a coordinate that is not finite",
                      "Remove the invalid points and save the scan again");
    }
  }
  const double height = ModelHeight(model);
  const ScanUnits units = DetectUnits(Extents(scan.points), height, scan, options);
  const double scale = MetresPerUnit(units);
  const Eigen::Matrix3d world_from_file = WorldFromScanAxes(options.scan_up_axis);
  PreparedScan out;
  std::vector<Eigen::Vector3d> file_m(scan.points.size());
  out.points.resize(scan.points.size());
  out.normals.assign(scan.points.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < scan.points.size(); ++i) {
    file_m[i] = scale * scan.points[i];
    out.points[i] = world_from_file * file_m[i];
    if (!scan.normals.empty()) out.normals[i] = world_from_file * scan.normals[i];
  }
  CheckUpAxis(file_m, Extents(out.points), height, scan, options);
  std::vector<std::string> done;
  if (units != ScanUnits::kMetre) done.push_back(ScanUnitsToString(units) + " to m (x " + FormatDouble(scale) + ")");
  if (options.scan_up_axis != ScanUpAxis::kZ) done.push_back(ScanUpAxisToString(options.scan_up_axis) + " up to z up");
  out.conversion = Join(done, "; ");
  out.floor.assign(out.points.size(), false);
  if (options.crop_floor) out.floor_points = CropFloor(options, &out);
  for (size_t i = 0; i < out.points.size(); ++i) {
    if (!out.floor[i]) out.kept.push_back(static_cast<int>(i));
  }
  if (out.kept.size() < 10) {
    ThrowInputError(scan.source, "only " + CountOf(out.kept.size(), "point") + " of the scan are not floor",
                    "Check the scan, or set crop_floor: false");
  }
  return out;
}

}  // namespace legtrack::internal
