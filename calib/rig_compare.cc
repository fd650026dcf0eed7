#include "calib/rig_compare.h"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/cli.h"
#include "core/error.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack::calib {
namespace {

// Largest |distortion displacement difference| over a grid of the reference camera's pixels, in
// pixels of the reference focal lengths.
double DistortionDifferencePx(const Camera& reference, const Camera& estimate) {
  constexpr int kCols = 17, kRows = 13;
  double worst = 0;
  for (int j = 0; j < kRows; ++j) {
    for (int i = 0; i < kCols; ++i) {
      const Eigen::Vector2d pixel(-0.5 + reference.width * i / (kCols - 1.0), -0.5 + reference.height * j / (kRows - 1.0));
      const UndistortResult u = reference.PixelToNormalized(pixel);
      if (!u.IsUsable()) continue;
      const Eigen::Vector2d diff = Distort(estimate.distortion, u.normalized) - Distort(reference.distortion, u.normalized);
      worst = std::max(worst, Eigen::Vector2d(reference.fx * diff.x(), reference.fy * diff.y()).norm());
    }
  }
  return worst;
}

}  // namespace

double CameraComparison::FocalRel() const { return std::max(std::abs(fx_rel), std::abs(fy_rel)); }

std::string RigComparison::BriefReport() const {
  char b[400];
  std::snprintf(b, sizeof(b),
                "%zu cameras (%s): focal %.4f%%, principal point %.3f px, centre %.3f mm, rotation %.4f deg, "
                "distortion %.3f px (worst camera each)",
                cameras.size(), alignment.c_str(), 100 * max_focal_rel, max_principal_px, max_centre_mm,
                max_rotation_deg, max_distortion_px);
  std::string s = b;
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
    Eigen::Matrix3Xd a(3, n), b(3, n);
    for (int c = 0; c < n; ++c) {
      a.col(c) = est[c]->CentreInWorld();
      b.col(c) = ref[c]->CentreInWorld();
    }
    const Eigen::Vector3d ma = a.rowwise().mean(), mb = b.rowwise().mean();
    const Eigen::Matrix3d h = (b.colwise() - mb) * (a.colwise() - ma).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h);
    const Eigen::Vector3d sv = svd.singularValues();
    if (n >= 3 && sv(1) > 1e-6 * std::max(sv(0), 1e-300)) {
      ref_from_est.rotation = NearestRotation(h);
      out.alignment = "kabsch on " + std::to_string(n) + " camera centres";
    } else {
      // R_ref = R_est R^T per camera: R = R_ref^T R_est, averaged.
      Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
      for (int c = 0; c < n; ++c) sum += ref[c]->cam_from_world.rotation.transpose() * est[c]->cam_from_world.rotation;
      ref_from_est.rotation = NearestRotation(sum);
      out.alignment = "mean rotation of " + std::to_string(n) + " camera" + (n > 1 ? "s" : "");
    }
    ref_from_est.translation = mb - ref_from_est.rotation * ma;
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
    cc.distortion_px = DistortionDifferencePx(r, e);
    out.max_focal_rel = std::max(out.max_focal_rel, cc.FocalRel());
    out.max_principal_px = std::max(out.max_principal_px, cc.principal_px.norm());
    out.max_centre_mm = std::max(out.max_centre_mm, cc.centre_mm.norm());
    out.max_rotation_deg = std::max(out.max_rotation_deg, cc.rotation_deg);
    out.max_distortion_px = std::max(out.max_distortion_px, cc.distortion_px);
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
         "displacement difference over the image in pixels";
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
    out << YAML::Key << "distortion_px" << YAML::Value << YamlNumber(c.distortion_px);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "max" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "focal_percent" << YAML::Value << YamlNumber(100 * comparison.max_focal_rel);
  out << YAML::Key << "principal_point_px" << YAML::Value << YamlNumber(comparison.max_principal_px);
  out << YAML::Key << "centre_mm" << YAML::Value << YamlNumber(comparison.max_centre_mm);
  out << YAML::Key << "rotation_deg" << YAML::Value << YamlNumber(comparison.max_rotation_deg);
  out << YAML::Key << "distortion_px" << YAML::Value << YamlNumber(comparison.max_distortion_px);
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

}  // namespace legtrack::calib
