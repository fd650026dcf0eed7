#include "calib/rig_compare.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calib/detections.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {
namespace {

// |distortion displacement difference| at a reference pixel, in pixels of the reference focal
// lengths; negative when the pixel does not undistort.
double DistortionDifferenceAt(const Camera& reference, const Camera& estimate, const Eigen::Vector2d& pixel) {
  const UndistortResult u = reference.PixelToNormalized(pixel);
  if (!u.IsUsable()) return -1;
  const Eigen::Vector2d diff = Distort(estimate.distortion, u.normalized) - Distort(reference.distortion, u.normalized);
  return Eigen::Vector2d(reference.fx * diff.x(), reference.fy * diff.y()).norm();
}

// The grid of the reference camera's pixels the whole-image figure is taken on (image corners included).
std::vector<Eigen::Vector2d> ImageGrid(const Camera& reference) {
  constexpr int kCols = 17, kRows = 13;
  std::vector<Eigen::Vector2d> grid;
  for (int j = 0; j < kRows; ++j) {
    for (int i = 0; i < kCols; ++i) {
      grid.emplace_back(-0.5 + reference.width * i / (kCols - 1.0), -0.5 + reference.height * j / (kRows - 1.0));
    }
  }
  return grid;
}

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Convex hull, counter-clockwise for x right and y up (the sign InsideHull's Cross expects), as the
// original double points: OpenCV picks them (its hull works in float; the area and the inside test
// below stay in double). Fewer than 3 points when degenerate.
std::vector<Eigen::Vector2d> ConvexHull(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 3) return points;
  std::vector<cv::Point2f> in;
  in.reserve(points.size());
  for (const Eigen::Vector2d& p : points) in.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  std::vector<int> indices;
  cv::convexHull(in, indices, /*clockwise=*/false, /*returnPoints=*/false);
  std::vector<Eigen::Vector2d> hull;
  for (int i : indices) hull.push_back(points[i]);
  return hull;
}

double HullArea(const std::vector<Eigen::Vector2d>& hull) {
  double twice = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * std::abs(twice);
}

bool InsideHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  if (hull.size() < 3) return false;
  for (size_t i = 0; i < hull.size(); ++i) {
    if (Cross(hull[i], hull[(i + 1) % hull.size()], p) < 0) return false;
  }
  return true;
}

void CompareDistortion(const Camera& r, const Camera& e, const std::vector<Eigen::Vector2d>* observed,
                       CameraComparison* cc) {
  const std::vector<Eigen::Vector2d> grid = ImageGrid(r);
  for (const Eigen::Vector2d& pixel : grid) {
    const double d = DistortionDifferenceAt(r, e, pixel);
    if (d > cc->distortion_px) {
      cc->distortion_px = d;
      cc->distortion_px_at = pixel;
    }
  }
  if (observed == nullptr || observed->empty()) return;
  cc->has_observed = true;
  cc->num_observed = static_cast<int>(observed->size());
  const std::vector<Eigen::Vector2d> hull = ConvexHull(*observed);
  cc->observed_hull_fraction = hull.size() >= 3 ? HullArea(hull) / (static_cast<double>(r.width) * r.height) : 0;
  for (const Eigen::Vector2d& pixel : *observed) {
    cc->distortion_observed_px = std::max(cc->distortion_observed_px, DistortionDifferenceAt(r, e, pixel));
  }
  for (const Eigen::Vector2d& pixel : grid) {
    if (InsideHull(hull, pixel)) {
      cc->distortion_observed_px = std::max(cc->distortion_observed_px, DistortionDifferenceAt(r, e, pixel));
    }
  }
}

}  // namespace

std::map<std::string, std::vector<Eigen::Vector2d>> ObservedPixels(const Detections& detections) {
  std::map<std::string, std::vector<Eigen::Vector2d>> out;
  for (const CameraDetections& camera : detections.cameras) {
    std::vector<Eigen::Vector2d>& pixels = out[camera.name];
    for (const FrameDetections& frame : camera.frames) {
      for (const TagDetection& tag : frame.tags) pixels.insert(pixels.end(), tag.corners.begin(), tag.corners.end());
      for (const PointDetection& point : frame.points) pixels.push_back(point.pixel);
    }
  }
  return out;
}

double CameraComparison::FocalRel() const { return std::max(std::abs(fx_rel), std::abs(fy_rel)); }

std::string RigComparison::BriefReport() const {
  char b[400];
  std::snprintf(b, sizeof(b),
                "%s (%s): focal %.4f%%, principal point %.3f px, centre %.3f mm, rotation %.4f deg, "
                "distortion %.3f px over the whole image",
                CountOf(cameras.size(), "camera").c_str(), alignment.c_str(), 100 * max_focal_rel,
                max_principal_px, max_centre_mm, max_rotation_deg, max_distortion_px);
  std::string s = b;
  if (num_observed_cameras > 0) {
    std::snprintf(b, sizeof(b), ", %.3f px over the observed region", max_distortion_observed_px);
    s += b;
    if (num_observed_cameras < static_cast<int>(cameras.size())) {
      s += " (" + CountOf(num_observed_cameras, "camera") + " with observations)";
    }
  }
  s += " (worst camera each)";
  if (!only_in_reference.empty()) s += "; only in the reference: " + Join(only_in_reference);
  if (!only_in_estimate.empty()) s += "; only in the estimate: " + Join(only_in_estimate);
  return s;
}

RigComparison CompareRigs(const Rig& reference, const Rig& estimate, const RigComparisonOptions& options) {
  RigComparison out;
  std::vector<const Camera*> ref, est;
  for (const Camera& c : reference.cameras) {
    const Camera* e = estimate.Find(c.name);
    if (e == nullptr) {
      out.only_in_reference.push_back(c.name);
      continue;
    }
    if (e->width != c.width || e->height != c.height) {
      ThrowInputError("camera " + c.name,
                      "image size " + std::to_string(e->width) + "x" + std::to_string(e->height) +
                          " in the estimate, " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                          " in the reference",
                      "Compare calibrations of the same cameras at the same resolution");
    }
    ref.push_back(&c);
    est.push_back(e);
  }
  for (const Camera& c : estimate.cameras) {
    if (reference.Find(c.name) == nullptr) out.only_in_estimate.push_back(c.name);
  }
  if (ref.empty()) {
    ThrowInputError("rigs", "no camera name in both rigs (reference: " + Join(reference.CameraNames()) +
                                "; estimate: " + Join(estimate.CameraNames()) + ")",
                    "Compare two calibrations of the same cameras");
  }
  const int n = static_cast<int>(ref.size());
  Rigid3d ref_from_est;
  out.alignment = "none";
  if (options.align) {
    std::vector<Eigen::Vector3d> centres_est(n), centres_ref(n);
    for (int c = 0; c < n; ++c) {
      centres_est[c] = est[c]->CentreInWorld();
      centres_ref[c] = ref[c]->CentreInWorld();
    }
    RigidFitSummary fit;
    if (FitRigidTransform(centres_est, centres_ref, &ref_from_est.rotation, &ref_from_est.translation, &fit) &&
        fit.IsSolutionUsable()) {
      out.alignment = "kabsch on " + std::to_string(n) + " camera centres";
    } else {
      // One or two cameras or collinear centres: R_ref = R_est R^T per camera, so R = R_ref^T R_est,
      // averaged; the translation maps the centres' mean.
      Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
      Eigen::Vector3d mean_est = Eigen::Vector3d::Zero(), mean_ref = Eigen::Vector3d::Zero();
      for (int c = 0; c < n; ++c) {
        sum += ref[c]->cam_from_world.rotation.transpose() * est[c]->cam_from_world.rotation;
        mean_est += centres_est[c];
        mean_ref += centres_ref[c];
      }
      mean_est /= n;
      mean_ref /= n;
      ref_from_est.rotation = NearestRotation(sum);
      ref_from_est.translation = mean_ref - ref_from_est.rotation * mean_est;
      out.alignment = "mean rotation of " + std::to_string(n) + " camera" + (n > 1 ? "s" : "");
    }
    out.aligned = true;
  }
  out.reference_from_estimate = ref_from_est;
  for (int c = 0; c < n; ++c) {
    const Camera& r = *ref[c];
    const Camera& e = *est[c];
    CameraComparison cc;
    cc.camera = r.name;
    cc.fx_rel = e.fx / r.fx - 1;
    cc.fy_rel = e.fy / r.fy - 1;
    cc.principal_px = Eigen::Vector2d(e.cx - r.cx, e.cy - r.cy);
    cc.centre_mm = 1000 * (ref_from_est * e.CentreInWorld() - r.CentreInWorld());
    // The estimate's camera seen from the reference world: cam_from_est * est_from_ref.
    const Eigen::Matrix3d cam_from_ref = e.cam_from_world.rotation * ref_from_est.rotation.transpose();
    cc.rotation_deg = LogSO3(cam_from_ref * r.cam_from_world.rotation.transpose()).norm() * 180 / M_PI;
    cc.distortion = e.distortion.ToVector() - r.distortion.ToVector();
    const auto obs = options.observed_pixels.find(r.name);
    CompareDistortion(r, e, obs == options.observed_pixels.end() ? nullptr : &obs->second, &cc);
    out.max_focal_rel = std::max(out.max_focal_rel, cc.FocalRel());
    out.max_principal_px = std::max(out.max_principal_px, cc.principal_px.norm());
    out.max_centre_mm = std::max(out.max_centre_mm, cc.centre_mm.norm());
    out.max_rotation_deg = std::max(out.max_rotation_deg, cc.rotation_deg);
    out.max_distortion_px = std::max(out.max_distortion_px, cc.distortion_px);
    if (cc.has_observed) {
      ++out.num_observed_cameras;
      out.max_distortion_observed_px = std::max(out.max_distortion_observed_px, cc.distortion_observed_px);
    }
    out.cameras.push_back(cc);
  }
  return out;
}

void WriteRigComparison(const std::filesystem::path& path, const RigComparison& comparison) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "alignment" << YAML::Value << comparison.alignment;
  const Rigid3d& t = comparison.reference_from_estimate;
  out << YAML::Key << "reference_from_estimate" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "R" << YAML::Value;
  EmitNumberList(out, {t.rotation(0, 0), t.rotation(0, 1), t.rotation(0, 2), t.rotation(1, 0), t.rotation(1, 1),
                       t.rotation(1, 2), t.rotation(2, 0), t.rotation(2, 1), t.rotation(2, 2)});
  out << YAML::Key << "t" << YAML::Value;
  EmitNumberList(out, {t.translation.x(), t.translation.y(), t.translation.z()});
  out << YAML::EndMap;
  out << YAML::Key << "units" << YAML::Value
      << "focal: relative error in percent; principal_point: pixels; centre: mm (after the alignment); "
         "rotation: degrees; distortion: coefficient differences (estimate - reference) and the largest "
         "displacement difference in pixels over the whole image (distortion_image_px, at the pixel "
         "distortion_image_at) and, when observations were given, over the observed region (the observed "
         "pixels and the image inside their convex hull: distortion_observed_px; observed_hull_fraction = "
         "hull area / image area)";
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const CameraComparison& c : comparison.cameras) {
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << c.camera;
    out << YAML::Key << "focal_percent" << YAML::Value;
    EmitNumberList(out, {100 * c.fx_rel, 100 * c.fy_rel});
    out << YAML::Key << "principal_point_px" << YAML::Value;
    EmitNumberList(out, {c.principal_px.x(), c.principal_px.y()});
    out << YAML::Key << "centre_mm" << YAML::Value;
    EmitNumberList(out, {c.centre_mm.x(), c.centre_mm.y(), c.centre_mm.z()});
    out << YAML::Key << "centre_error_mm" << YAML::Value << YamlNumber(c.centre_mm.norm());
    out << YAML::Key << "rotation_deg" << YAML::Value << YamlNumber(c.rotation_deg);
    out << YAML::Key << "distortion" << YAML::Value;
    EmitNumberList(out, {c.distortion(0), c.distortion(1), c.distortion(2), c.distortion(3), c.distortion(4)});
    out << YAML::Key << "distortion_image_px" << YAML::Value << YamlNumber(c.distortion_px);
    out << YAML::Key << "distortion_image_at" << YAML::Value;
    EmitNumberList(out, {c.distortion_px_at.x(), c.distortion_px_at.y()});
    if (c.has_observed) {
      out << YAML::Key << "distortion_observed_px" << YAML::Value << YamlNumber(c.distortion_observed_px);
      out << YAML::Key << "observed_pixels" << YAML::Value << c.num_observed;
      out << YAML::Key << "observed_hull_fraction" << YAML::Value << YamlNumber(c.observed_hull_fraction);
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "max" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "focal_percent" << YAML::Value << YamlNumber(100 * comparison.max_focal_rel);
  out << YAML::Key << "principal_point_px" << YAML::Value << YamlNumber(comparison.max_principal_px);
  out << YAML::Key << "centre_mm" << YAML::Value << YamlNumber(comparison.max_centre_mm);
  out << YAML::Key << "rotation_deg" << YAML::Value << YamlNumber(comparison.max_rotation_deg);
  out << YAML::Key << "distortion_image_px" << YAML::Value << YamlNumber(comparison.max_distortion_px);
  if (comparison.num_observed_cameras > 0) {
    out << YAML::Key << "distortion_observed_px" << YAML::Value << YamlNumber(comparison.max_distortion_observed_px);
  }
  out << YAML::EndMap;
  if (!comparison.only_in_reference.empty()) {
    out << YAML::Key << "only_in_reference" << YAML::Value << YAML::Flow << comparison.only_in_reference;
  }
  if (!comparison.only_in_estimate.empty()) {
    out << YAML::Key << "only_in_estimate" << YAML::Value << YAML::Flow << comparison.only_in_estimate;
  }
  out << YAML::EndMap;
  WriteYamlAtomically(path, out);
}

}  // namespace legtrack
