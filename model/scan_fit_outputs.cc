// The scan fit's files (model/scan_fit_outputs.h).
#include "model/scan_fit_outputs.h"

#include <yaml-cpp/yaml.h>

#include "core/cli.h"
#include "core/error.h"
#include "core/output_transaction.h"
#include "core/yaml_io.h"
#include "model/model_io.h"
#include "model/motion_io.h"

namespace legtrack {

void EmitScanFitSummary(YAML::Emitter& out, const ScanFitSummary& s) {
  out << YAML::BeginMap;
  out << YAML::Key << "scan" << YAML::Value << s.scan;
  out << YAML::Key << "scan_points" << YAML::Value << s.scan_points;
  out << YAML::Key << "normals" << YAML::Value << s.normals;
  out << YAML::Key << "conversion" << YAML::Value << (s.conversion.empty() ? "none" : s.conversion);
  out << YAML::Key << "floor_points" << YAML::Value << s.floor_points;
  out << YAML::Key << "outlier_points" << YAML::Value << s.outlier_points;
  out << YAML::Key << "unmatched_points" << YAML::Value << s.unmatched_points;
  out << YAML::Key << "fitted_points" << YAML::Value << s.fitted_points;
  out << YAML::Key << "start_scale" << YAML::Value << YamlNumber(s.start_scale);
  out << YAML::Key << "start_heading_rad" << YAML::Value << YamlNumber(s.heading);
  out << YAML::Key << "headings_tried" << YAML::Value << s.headings_tried;
  out << YAML::Key << "rounds" << YAML::Value << s.rounds;
  out << YAML::Key << "solver_iterations" << YAML::Value << s.solver_iterations;
  out << YAML::Key << "start_cost_m2_per_point" << YAML::Value << YamlNumber(s.start_cost);
  out << YAML::Key << "final_cost_m2_per_point" << YAML::Value << YamlNumber(s.final_cost);
  out << YAML::Key << "residual_m" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "mean" << YAML::Value << YamlNumber(s.mean_residual);
  out << YAML::Key << "median" << YAML::Value << YamlNumber(s.median_residual);
  out << YAML::Key << "max" << YAML::Value << YamlNumber(s.max_residual) << YAML::EndMap;
  out << YAML::Key << "segments" << YAML::Value << YAML::BeginSeq;
  for (const auto& seg : s.segments) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << seg.segment;
    out << YAML::Key << "points" << YAML::Value << seg.points;
    out << YAML::Key << "mean_m" << YAML::Value << YamlNumber(seg.mean);
    out << YAML::Key << "max_m" << YAML::Value << YamlNumber(seg.max) << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : s.warnings) out << w;
  out << YAML::EndSeq << YAML::EndMap;
}

void WriteScanFitOutputs(const ScanFitResult& fit, const std::filesystem::path& dir, bool picture,
                         const ScanFitPictureOptions& picture_options) {
  picture_options.Validate();
  const LegModel subject = LegModel::FromDefinition(fit.subject, "the fitted subject");
  WriteLegModel(dir / "subject.yaml", subject);
  PoseFile pose;
  pose.pose = fit.pose;
  WritePoseYaml(dir / "scan_pose.yaml", pose);
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "program" << YAML::Value << VersionString();
  out << YAML::Key << "scan_fit" << YAML::Value;
  EmitScanFitSummary(out, fit.summary);
  out << YAML::EndMap;
  WriteYamlAtomically(dir / "scan_fit.yaml", out);
  if (picture) WriteScanFitPicture(fit, dir / "scan_fit.png", picture_options);
}

ScanFitSummary RunScanFit(const ScanFitRequest& request) {
  request.fit.Validate();
  request.picture_options.Validate();
  if (request.out.empty()) ThrowInputError("ScanFitRequest.out", "no output folder given");
  CheckOutputFolder(request.out, "the output folder");
  const LegModel model = ReadLegModel(request.model);
  ScanFitResult fit = FitScanFile(request.scan, model, request.fit);
  StagedOutputFolder folder(request.out, request.overwrite, "legtrack-fit");
  {
    OutputTransaction transaction;
    WriteScanFitOutputs(fit, folder.staging(), request.picture, request.picture_options);
    transaction.Commit();
  }
  folder.Commit();
  return fit.summary;
}

}  // namespace legtrack
