#include "calib/calibration_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/log.h"
#include "core/rig_io.h"
#include "core/yaml_io.h"

namespace legtrack::calib {
namespace {

namespace fs = std::filesystem;

fs::path Beside(const fs::path& rig, const std::string& suffix) {
  return rig.parent_path() / (rig.stem().string() + suffix);
}

double Round(double x, double digits = 1e6) { return std::round(x * digits) / digits; }

// Green (0) -> yellow (0.5) -> red (1), BGR.
cv::Scalar Colour(double t) {
  t = std::clamp(t, 0.0, 1.0);
  if (t < 0.5) return cv::Scalar(0, 200 + 40 * t, 510 * t);
  return cv::Scalar(0, 220 * (2 - 2 * t), 255);
}

void WriteCoverage(const fs::path& path, const Camera& camera, const CalibrationResult& result) {
  cv::Mat image(camera.height, camera.width, CV_8UC3, cv::Scalar(40, 40, 40));
  std::vector<double> norms;
  for (const auto& o : result.observations)
    if (o.camera == camera.name && !o.outlier) norms.push_back(o.Norm());
  std::sort(norms.begin(), norms.end());
  // Robust sigma of the norm (the median of a 2-D Gaussian's norm is 1.177 sigma).
  const double sigma = norms.empty() ? 1.0 : std::max(1e-3, norms[norms.size() / 2] / 1.1774);
  for (const auto& o : result.observations) {
    if (o.camera != camera.name) continue;
    const cv::Point p(static_cast<int>(std::lround(o.observed.x())), static_cast<int>(std::lround(o.observed.y())));
    if (o.outlier) {
      cv::drawMarker(image, p, cv::Scalar(0, 0, 255), cv::MARKER_TILTED_CROSS, 15, 2);
    } else {
      cv::circle(image, p, 4, Colour(o.Norm() / (4 * sigma)), cv::FILLED, cv::LINE_AA);
    }
  }
  cv::putText(image, camera.name + ": corners coloured by residual, green 0, yellow 2 sigma, red 4 sigma = " +
                         std::to_string(4 * sigma).substr(0, 5) + " px; x = outlier",
              cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  std::vector<uchar> png;
  LEGTRACK_CHECK(cv::imencode(".png", image, png)) << "PNG encoding failed for " << path;
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace

std::string CalibrationReportYaml(const CalibrationResult& r, const CalibrationOptions& options) {
  YAML::Emitter out;
  out << YAML::Comment("legtrack calibration report. Residual = projected - observed, pixels (OpenCV pixel "
                       "convention). Standard deviations from the covariance of the final solve.");
  out << YAML::BeginMap;
  const CalibrationSummary& s = r.summary;
  out << YAML::Key << "summary" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "termination" << YAML::Value << CalibrationTerminationToString(s.termination);
  out << YAML::Key << "usable" << YAML::Value << s.IsSolutionUsable();
  out << YAML::Key << "message" << YAML::Value << s.message;
  out << YAML::Key << "iterations" << YAML::Value << s.iterations;
  out << YAML::Key << "initial_cost" << YAML::Value << YamlNumber(s.initial_cost);
  out << YAML::Key << "final_cost" << YAML::Value << YamlNumber(s.final_cost);
  out << YAML::Key << "initial_rms_px" << YAML::Value << YamlNumber(s.initial_rms_px);
  out << YAML::Key << "rms_px" << YAML::Value << YamlNumber(s.rms_px);
  out << YAML::Key << "observations" << YAML::Value << s.num_observations;
  out << YAML::Key << "outliers" << YAML::Value << s.num_outliers;
  out << YAML::Key << "cameras" << YAML::Value << s.num_cameras;
  out << YAML::Key << "instants" << YAML::Value << s.num_instants;
  out << YAML::Key << "world_frame_instant" << YAML::Value << r.world_frame_instant;
  out << YAML::Key << "seconds" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "initialization" << YAML::Value << YamlNumber(Round(s.initialization_seconds, 1e3));
  out << YAML::Key << "solve" << YAML::Value << YamlNumber(Round(s.solve_seconds, 1e3));
  out << YAML::Key << "covariance" << YAML::Value << YamlNumber(Round(s.covariance_seconds, 1e3));
  out << YAML::Key << "diagnostics" << YAML::Value << YamlNumber(Round(s.diagnostics_seconds, 1e3));
  out << YAML::Key << "total" << YAML::Value << YamlNumber(Round(s.total_seconds, 1e3));
  out << YAML::EndMap << YAML::EndMap;

  out << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : r.warnings) out << w;
  out << YAML::EndSeq;

  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (size_t c = 0; c < r.cameras.size(); ++c) {
    const CameraReport& cr = r.cameras[c];
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << cr.camera;
    out << YAML::Key << "views" << YAML::Value << cr.num_views;
    out << YAML::Key << "posed_views" << YAML::Value << cr.num_posed_views;
    out << YAML::Key << "observations" << YAML::Value << cr.num_observations;
    out << YAML::Key << "outliers" << YAML::Value << cr.num_outliers;
    out << YAML::Key << "rms_px" << YAML::Value << YamlNumber(Round(cr.rms_px));
    out << YAML::Key << "initial_rms_px" << YAML::Value << YamlNumber(Round(cr.initial_rms_px));
    out << YAML::Key << "coverage" << YAML::Value << YamlNumber(Round(cr.coverage, 1e4));
    if (c < r.uncertainty.size() && r.uncertainty[c].valid) {
      const CameraUncertainty& u = r.uncertainty[c];
      out << YAML::Key << "standard_deviation" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "focal_px";
      EmitNumberList(out, {Round(u.fx_px), Round(u.fy_px)});
      out << YAML::Key << "principal_point_px";
      EmitNumberList(out, {Round(u.cx_px), Round(u.cy_px)});
      out << YAML::Key << "distortion";
      EmitNumberList(out, {Round(u.distortion(0), 1e9), Round(u.distortion(1), 1e9), Round(u.distortion(2), 1e9),
                           Round(u.distortion(3), 1e9), Round(u.distortion(4), 1e9)});
      out << YAML::Key << "centre_mm";
      EmitNumberList(out, {Round(u.centre_mm.x()), Round(u.centre_mm.y()), Round(u.centre_mm.z())});
      out << YAML::Key << "rotation_deg";
      EmitNumberList(out, {Round(u.rotation_deg.x()), Round(u.rotation_deg.y()), Round(u.rotation_deg.z())});
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  const WandCheck& w = r.wand;
  out << YAML::Key << "wand_check" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "distances" << YAML::Value << w.num_distances;
  out << YAML::Key << "instants" << YAML::Value << w.num_instants;
  out << YAML::Key << "mean_abs_error_mm" << YAML::Value << YamlNumber(Round(w.mean_abs_error_mm));
  out << YAML::Key << "rms_error_mm" << YAML::Value << YamlNumber(Round(w.rms_error_mm));
  out << YAML::Key << "max_abs_error_mm" << YAML::Value << YamlNumber(Round(w.max_abs_error_mm));
  out << YAML::Key << "worst" << YAML::Value << w.worst;
  out << YAML::EndMap;

  out << YAML::Key << "time_offsets" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : r.time_offsets) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "camera" << YAML::Value << t.camera;
    out << YAML::Key << "instants" << YAML::Value << t.num_instants;
    out << YAML::Key << "offset_frames" << YAML::Value << YamlNumber(Round(t.offset_frames));
    out << YAML::Key << "standard_error_frames" << YAML::Value << YamlNumber(Round(t.standard_error_frames));
    out << YAML::Key << "offset_seconds" << YAML::Value << YamlNumber(Round(t.offset_seconds, 1e9));
    out << YAML::Key << "suspicious" << YAML::Value << t.suspicious;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;

  auto emit_observation = [&](const ObservationResidual& o) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "camera" << YAML::Value << o.camera;
    out << YAML::Key << "frame" << YAML::Value << o.frame;
    out << YAML::Key << "tag" << YAML::Value << o.tag_id;
    out << YAML::Key << "corner" << YAML::Value << o.corner;
    out << YAML::Key << "residual_px" << YAML::Value << YamlNumber(Round(o.Norm()));
    out << YAML::EndMap;
  };
  std::vector<const ObservationResidual*> sorted;
  for (const auto& o : r.observations) sorted.push_back(&o);
  std::sort(sorted.begin(), sorted.end(),
            [](const ObservationResidual* a, const ObservationResidual* b) { return a->Norm() > b->Norm(); });
  out << YAML::Key << "rejected_outliers" << YAML::Value << YAML::BeginSeq;
  for (const auto* o : sorted)
    if (o->outlier) emit_observation(*o);
  out << YAML::EndSeq;
  out << YAML::Key << "worst_observations" << YAML::Value << YAML::BeginSeq;
  int n = 0;
  for (const auto* o : sorted) {
    if (o->outlier) continue;
    if (n++ >= options.num_worst_observations) break;
    emit_observation(*o);
  }
  out << YAML::EndSeq;

  out << YAML::Key << "images" << YAML::Value << YAML::BeginSeq;
  for (const auto& i : r.images) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "camera" << YAML::Value << i.camera << YAML::Key << "frame"
        << YAML::Value << i.frame << YAML::Key << "observations" << YAML::Value << i.num_observations << YAML::Key
        << "rms_px" << YAML::Value << YamlNumber(Round(i.rms_px)) << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "tags" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : r.tags) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << t.tag_id << YAML::Key
        << "observations" << YAML::Value << t.num_observations << YAML::Key << "rms_px" << YAML::Value
        << YamlNumber(Round(t.rms_px)) << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string CalibrationOptionsYaml(const CalibrationOptions& o, const CalibrationRunInputs& in) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "inputs" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "target" << YAML::Value << in.target.string();
  out << YAML::Key << "images" << YAML::Value << in.images.string();
  out << YAML::Key << "detections" << YAML::Value << in.detections.string();
  out << YAML::Key << "fixed_intrinsics" << YAML::Value << in.fixed_intrinsics.string();
  out << YAML::Key << "out" << YAML::Value << in.out.string();
  out << YAML::EndMap;
  out << YAML::Key << "intrinsics" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "estimate_k3" << YAML::Value << o.intrinsics.estimate_k3;
  out << YAML::Key << "estimate_tangential" << YAML::Value << o.intrinsics.estimate_tangential;
  out << YAML::Key << "estimate_radial" << YAML::Value << o.intrinsics.estimate_radial;
  out << YAML::Key << "estimate_principal_point" << YAML::Value << o.intrinsics.estimate_principal_point;
  out << YAML::EndMap;
  out << YAML::Key << "floor_frame" << YAML::Value << o.world.floor_frame;
  out << YAML::Key << "reference_camera" << YAML::Value << o.reference_camera;
  out << YAML::Key << "min_face_tags" << YAML::Value << o.min_face_tags;
  out << YAML::Key << "min_pnp_tags" << YAML::Value << o.min_pnp_tags;
  out << YAML::Key << "min_planar_views" << YAML::Value << o.min_planar_views;
  out << YAML::Key << "max_planar_views" << YAML::Value << o.max_planar_views;
  out << YAML::Key << "huber_scale_px" << YAML::Value << YamlNumber(o.huber_scale_px);
  out << YAML::Key << "outlier_sigmas" << YAML::Value << YamlNumber(o.outlier_sigmas);
  out << YAML::Key << "min_outlier_px" << YAML::Value << YamlNumber(o.min_outlier_px);
  out << YAML::Key << "max_iterations" << YAML::Value << o.max_iterations;
  out << YAML::Key << "function_tolerance" << YAML::Value << YamlNumber(o.function_tolerance);
  out << YAML::Key << "parameter_tolerance" << YAML::Value << YamlNumber(o.parameter_tolerance);
  out << YAML::Key << "num_threads" << YAML::Value << o.num_threads;
  out << YAML::Key << "compute_covariance" << YAML::Value << o.compute_covariance;
  out << YAML::Key << "num_worst_observations" << YAML::Value << o.num_worst_observations;
  out << YAML::Key << "frame_rate" << YAML::Value << YamlNumber(o.frame_rate);
  out << YAML::Key << "time_offset_sigmas" << YAML::Value << YamlNumber(o.time_offset_sigmas);
  out << YAML::Key << "min_time_offset_frames" << YAML::Value << YamlNumber(o.min_time_offset_frames);
  out << YAML::Key << "min_views_warning" << YAML::Value << o.min_views_warning;
  out << YAML::Key << "min_coverage_warning" << YAML::Value << YamlNumber(o.min_coverage_warning);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void WriteCalibrationOutputs(const CalibrationResult& result, const CalibrationOptions& options,
                             const CalibrationRunInputs& inputs) {
  const fs::path& rig = inputs.out;
  WriteFileAtomically(Beside(rig, "_report.yaml"), CalibrationReportYaml(result, options));
  WriteFileAtomically(Beside(rig, "_options.yaml"), CalibrationOptionsYaml(options, inputs));
  for (const Camera& camera : result.rig.cameras) {
    WriteCoverage(Beside(rig, "_coverage_" + camera.name + ".png"), camera, result);
  }
  WriteRig(rig, result.rig);  // last: its presence means the run completed
}

CalibrationResult RunCalibration(const CalibrationRunInputs& inputs, const CalibrationOptions& options,
                                 const DetectionRunOptions& detection_options) {
  ValidateCalibrationOptions(options);
  if (inputs.out.empty()) ThrowInputError("--out", "no output rig file given");
  if (inputs.images.empty() && inputs.detections.empty()) {
    ThrowInputError("--images/--detections", "neither given", "Give the images folder, a detections folder, or both");
  }
  const Target target = ReadTarget(inputs.target);
  std::optional<Rig> fixed;
  if (!inputs.fixed_intrinsics.empty()) fixed = ReadRig(inputs.fixed_intrinsics);
  Detections detections;
  CalibrationRunInputs resolved = inputs;
  if (!inputs.images.empty()) {
    if (resolved.detections.empty()) resolved.detections = Beside(inputs.out, "_detections");
    DetectionRunSummary summary;
    detections = RunDetection(target, inputs.images, resolved.detections, detection_options, &summary);
    LogInfo(summary.BriefReport());
    for (const auto& w : summary.warnings) LogWarning(w);
  } else {
    detections = ReadDetections(inputs.detections);
  }
  const std::string target_kind = target.IsPointTarget() ? target.kind : "";
  if (detections.point_target != target_kind) {
    ThrowInputError(inputs.detections.string(),
                    "detections of " + (detections.point_target.empty() ? std::string("tags") : detections.point_target) +
                        " but the target is " + (target_kind.empty() ? std::string("a tag target") : "a " + target_kind),
                    "Detect again with this target (legtrack-calibrate detect)");
  }
  if (!target.IsPointTarget() && detections.family != target.family) {
    ThrowInputError(inputs.detections.string(),
                    std::string("detections of family ") + TagFamilyToString(detections.family) +
                        " but the target is " + TagFamilyToString(target.family));
  }
  CalibrationResult result = Calibrate(target, detections, options, fixed ? &*fixed : nullptr);
  WriteCalibrationOutputs(result, options, resolved);
  return result;
}

}  // namespace legtrack::calib
