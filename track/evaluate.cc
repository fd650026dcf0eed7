#include "track/evaluate.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/option_yaml.h"
#include "core/output_transaction.h"
#include "core/text.h"
#include "core/yaml_io.h"
#include "prior/training_set.h"
#include "track/evaluate_charts.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

constexpr const char* kTool = "legtrack-evaluate";

bool ValidLabel(const std::string& label) {
  if (label.empty() || label[0] == '.' || label[0] == '-') return false;
  for (const char c : label) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

// The cells of one CSV line; double quotes group a cell (a doubled quote inside is one quote).
std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      if (quoted && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else {
        quoted = !quoted;
      }
    } else if (c == ',' && !quoted) {
      cells.emplace_back();
    } else if (c != '\r') {
      cells.back() += c;
    }
  }
  return cells;
}

// A tracked run's motion and, for a folder, its diagnostics.
struct TrackedInput {
  ComparedMotion motion;
  std::optional<TrackerDiagnostics> diagnostics;
};

TrackedInput ReadTrackedInput(const TrackedRun& run, const std::string& source_model) {
  TrackedInput input;
  if (fs::is_directory(run.path)) {
    const fs::path angles = run.path / "angles.csv";
    if (!fs::is_regular_file(angles)) {
      ThrowInputError(run.path.string() + " (--tracked " + run.label + ")", "the folder holds no angles.csv",
                      "Give the tracker's output folder (legtrack-track --out), or an angles CSV / .mot file");
    }
    input.motion = ReadComparedMotion(angles, source_model);
    const fs::path diagnostics = run.path / "diagnostics.csv";
    if (fs::is_regular_file(diagnostics)) input.diagnostics = ReadTrackerDiagnostics(diagnostics);
  } else {
    input.motion = ReadComparedMotion(run.path, source_model);
  }
  return input;
}

// An existing non-empty --out is replaced only when it is an earlier evaluation's folder.
void CheckOutFolder(const fs::path& out) {
  CheckOutputFolder(out, "--out");
  std::error_code ec;
  if (!fs::is_directory(out, ec) || fs::is_empty(out, ec)) return;
  std::ifstream marker(out / kOutputFolderMarker);
  std::string text;
  std::getline(marker, text);
  if (!IsOurOutputFolder(out)) {
    ThrowInputError(out.string() + " (--out)", "the folder exists and holds files this program did not write",
                    "Choose another folder (nothing in it was changed)");
  }
  if (!text.starts_with(std::string("written by ") + kTool)) {
    ThrowInputError(out.string() + " (--out)", "the folder is another legtrack stage's output (" + text + ")",
                    "Choose a folder of its own for the evaluation (nothing in it was changed)");
  }
}

void CheckRequest(const EvaluateRequest& request) {
  request.options.Validate();
  if (request.tracked.empty()) {
    ThrowInputError("--tracked", "no tracked run given", "Pass --tracked DIR (or LABEL=DIR) once per run");
  }
  if (request.reference.empty()) ThrowInputError("--reference", "no reference motion given", "Pass --reference FILE");
  if (request.out_dir.empty()) ThrowInputError("--out", "no output folder given", "Pass --out DIR");
  std::set<std::string> labels;
  for (const TrackedRun& run : request.tracked) {
    if (!ValidLabel(run.label)) {
      ThrowInputError("--tracked " + run.label + "=" + run.path.string(),
                      "the label '" + run.label + "' is not a file-name part (letters, digits, '_', '-', '.')",
                      "Name the run: --tracked prior=" + run.path.string());
    }
    if (!labels.insert(run.label).second) {
      ThrowInputError("--tracked " + run.label + "=" + run.path.string(), "the label '" + run.label + "' is used twice",
                      "Give each run its own label: --tracked LABEL=DIR");
    }
    if (!fs::exists(run.path)) {
      ThrowInputError(run.path.string() + " (--tracked " + run.label + ")", "no such folder or file",
                      "Give the tracker's output folder, or an angles CSV / .mot file");
    }
  }
  CheckOutFolder(request.out_dir);
}

std::string Fixed(double value, int decimals) {
  return std::isfinite(value) ? FormatFixed(value, decimals) : "-";
}

std::string RangesText(const LossOfTrack& loss) {
  std::vector<std::string> parts;
  for (const auto& [first, last] : loss.ranges) {
    parts.push_back(first == last ? std::to_string(first) : std::to_string(first) + "-" + std::to_string(last));
  }
  return Join(parts, ", ");
}

std::string LossText(const RunEvaluation& run) {
  const std::string what = "a knee off by more than " + FormatDouble(run.loss_threshold) + " deg";
  if (!run.loss.lost) return "none (" + what + ")";
  return "at frame " + std::to_string(run.loss.first_frame) + " (" + Fixed(run.loss.first_time, 3) + " s; " + what +
         "), " + CountOf(run.loss.frames_over, "frame") + " over: " + RangesText(run.loss);
}

std::string AlignmentText(const Alignment& a) {
  std::string text = "by " + std::string(a.method == TimeAlignment::kXcorr ? "cross-correlating the knees" : "timestamps") +
                     " (" + a.reason + "): lag " + Fixed(a.lag, 4) + " s = " + Fixed(a.lag_frames, 2) + " frames";
  if (a.method == TimeAlignment::kXcorr) text += ", knee correlation " + Fixed(a.correlation, 4);
  return text;
}

void AppendJointTable(const RunEvaluation& run, std::ostringstream& md) {
  md << "| joint | RMSE (deg) | max (deg) | bias (deg) | offset-removed RMSE (deg) |\n";
  md << "| --- | ---: | ---: | ---: | ---: |\n";
  double mean_or = 0.0;
  for (const JointEvaluation& je : run.joints) {
    const ErrorStatistics& s = je.degrees;
    md << "| " << kJointNames[je.joint] << " | " << Fixed(s.rmse, 2) << " | " << Fixed(s.max_abs, 2) << " | "
       << Fixed(s.bias, 2) << " | " << Fixed(s.offset_removed_rmse, 2) << " |\n";
    mean_or += s.offset_removed_rmse / static_cast<double>(run.joints.size());
  }
  md << "| **mean over " << CountOf(run.joints.size(), "joint") << "** | **" << Fixed(run.mean_rmse, 2)
     << "** | | | **" << Fixed(mean_or, 2) << "** |\n\n";
}

void AppendPelvisTable(const RunEvaluation& run, std::ostringstream& md) {
  if (!run.pelvis) {
    md << "Pelvis: not compared (one of the motions has no pelvis).\n\n";
    return;
  }
  md << "| pelvis | RMSE | max | bias | offset-removed RMSE |\n| --- | ---: | ---: | ---: | ---: |\n";
  const ErrorStatistics& d = run.pelvis_distance;
  md << "| position, 3-D distance (cm) | " << Fixed(100 * d.rmse, 2) << " | " << Fixed(100 * d.max_abs, 2)
     << " | | |\n";
  const char* axes[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const ErrorStatistics& s = run.pelvis_axis[a];
    md << "| position " << axes[a] << " (cm) | " << Fixed(100 * s.rmse, 2) << " | " << Fixed(100 * s.max_abs, 2)
       << " | " << Fixed(100 * s.bias, 2) << " | " << Fixed(100 * s.offset_removed_rmse, 2) << " |\n";
  }
  const ErrorStatistics& o = run.pelvis_orientation;
  md << "| orientation (deg) | " << Fixed(o.rmse, 2) << " | " << Fixed(o.max_abs, 2) << " | | |\n\n";
}

std::string DetectorText(const DetectorAgreement& a) {
  std::string text = "flagged " + CountOf(a.flagged, "frame") + " of " + std::to_string(a.compared);
  if (a.first_flagged >= 0) text += " (first " + std::to_string(a.first_flagged) + ")";
  text += "; of the " + CountOf(a.reference_lost, "frame") + " lost against the reference";
  if (a.first_lost >= 0) text += " (first " + std::to_string(a.first_lost) + ")";
  return text + " " + std::to_string(a.hits) + " flagged, " + std::to_string(a.misses) + " missed; " +
         CountOf(a.false_alarms, "false alarm");
}

void AppendRun(const EvaluationSummary& summary, size_t r, std::ostringstream& md) {
  const RunEvaluation& run = summary.runs[r];
  md << "## " << run.label << "\n\n";
  md << "- tracked: `" << run.source.string() << "`, " << run.format << "; " << CountOf(run.tracked_frames, "frame")
     << ", compared: " << CountOf(run.compared_frames, "frame") << "\n";
  md << "- aligned " << AlignmentText(run.alignment) << "\n";
  md << "- loss of track: " << LossText(run) << "\n";
  if (!run.missing_in_tracked.empty()) md << "- not in the tracked run: " << Join(run.missing_in_tracked) << "\n";
  if (!run.missing_in_reference.empty()) md << "- not in the reference: " << Join(run.missing_in_reference) << "\n";
  if (const auto& d = summary.diagnostics[r]) {
    md << "- tracker diagnostics: " << CountOf(d->rows, "row");
    if (d->has_confidence) {
      md << ", mean confidence " << Fixed(d->mean_confidence, 3) << " (lowest " << Fixed(d->min_confidence, 3)
         << " at frame " << d->min_confidence_frame << ")";
    }
    md << "\n";
  }
  if (r < summary.detector.size() && summary.detector[r]) {
    md << "- the tracker's loss detector: " << DetectorText(*summary.detector[r]) << "\n";
  }
  md << "\n";
  AppendJointTable(run, md);
  AppendPelvisTable(run, md);
}

// The RMSE of every run side by side (more than one run).
void AppendComparison(const EvaluationSummary& summary, std::ostringstream& md) {
  md << "## All runs: RMSE (deg)\n\n| joint |";
  for (const RunEvaluation& run : summary.runs) md << " " << run.label << " |";
  md << "\n| --- |";
  for (size_t r = 0; r < summary.runs.size(); ++r) md << " ---: |";
  md << "\n";
  for (int j = 0; j < kNumJoints; ++j) {
    bool any = false;
    for (const RunEvaluation& run : summary.runs) any = any || std::isfinite(run.RmseOf(j));
    if (!any) continue;
    md << "| " << kJointNames[j] << " |";
    for (const RunEvaluation& run : summary.runs) md << " " << Fixed(run.RmseOf(j), 2) << " |";
    md << "\n";
  }
  md << "| **mean** |";
  for (const RunEvaluation& run : summary.runs) md << " **" << Fixed(run.mean_rmse, 2) << "** |";
  md << "\n| first frame lost |";
  for (const RunEvaluation& run : summary.runs) md << " " << (run.loss.lost ? std::to_string(run.loss.first_frame) : "none") << " |";
  md << "\n\n";
}

std::string CsvCell(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::string EvaluationCsv(const EvaluationSummary& summary) {
  std::ostringstream csv;
  csv << "run,quantity,unit,frames,rmse,max_abs,bias,offset_removed_rmse\n";
  auto row = [&](const std::string& run, const std::string& quantity, const char* unit, const ErrorStatistics& s,
                 double scale) {
    csv << CsvCell(run) << "," << quantity << "," << unit << "," << s.frames << "," << FormatDouble(scale * s.rmse)
        << "," << FormatDouble(scale * s.max_abs) << "," << FormatDouble(scale * s.bias) << ","
        << FormatDouble(scale * s.offset_removed_rmse) << "\n";
  };
  for (const RunEvaluation& run : summary.runs) {
    for (const JointEvaluation& je : run.joints) row(run.label, std::string(kJointNames[je.joint]), "deg", je.degrees, 1.0);
    if (!run.pelvis) continue;
    row(run.label, "pelvis_distance", "m", run.pelvis_distance, 1.0);
    const char* axes[] = {"pelvis_tx", "pelvis_ty", "pelvis_tz"};
    for (int a = 0; a < 3; ++a) row(run.label, axes[a], "m", run.pelvis_axis[a], 1.0);
    row(run.label, "pelvis_orientation", "deg", run.pelvis_orientation, 1.0);
  }
  return csv.str();
}

void WriteErrorCurves(const RunEvaluation& run, const fs::path& path) {
  std::vector<std::string> header = {"frame", "time", "reference_time"};
  for (const JointEvaluation& je : run.joints) header.push_back(std::string(kJointNames[je.joint]) + "_error_deg");
  if (run.pelvis) {
    header.emplace_back("pelvis_distance_m");
    header.emplace_back("pelvis_orientation_deg");
  }
  std::vector<std::vector<double>> rows;
  for (size_t k = 0; k < run.frame.size(); ++k) {
    std::vector<double> row = {static_cast<double>(run.frame[k]), run.time[k], run.reference_time[k]};
    for (const JointEvaluation& je : run.joints) row.push_back(run.joint_error[k](je.joint));
    if (run.pelvis) {
      row.push_back(run.pelvis_distance_error[k]);
      row.push_back(run.pelvis_orientation_error[k]);
    }
    rows.push_back(std::move(row));
  }
  WriteNumericCsv(path, header, rows,
                  {"legtrack-evaluate errors of " + run.label + ": tracked - reference, degrees and metres, per compared frame"});
}

void EmitStatistics(YAML::Emitter& y, const char* key, const ErrorStatistics& s) {
  y << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
  y << YAML::Key << "rmse" << YAML::Value << YamlNumber(s.rmse) << YAML::Key << "max_abs" << YAML::Value
    << YamlNumber(s.max_abs) << YAML::Key << "bias" << YAML::Value << YamlNumber(s.bias) << YAML::Key
    << "offset_removed_rmse" << YAML::Value << YamlNumber(s.offset_removed_rmse) << YAML::EndMap;
}

void EmitRun(YAML::Emitter& y, const RunEvaluation& run, const std::optional<DetectorAgreement>& detector,
             const std::string& sha256) {
  y << YAML::BeginMap;
  y << YAML::Key << "label" << YAML::Value << run.label << YAML::Key << "source" << YAML::Value << run.source.string();
  y << YAML::Key << "sha256" << YAML::Value << sha256 << YAML::Key << "format" << YAML::Value << run.format;
  y << YAML::Key << "alignment" << YAML::Value << TimeAlignmentToString(run.alignment.method);
  y << YAML::Key << "alignment_reason" << YAML::Value << run.alignment.reason;
  y << YAML::Key << "lag_s" << YAML::Value << YamlNumber(run.alignment.lag);
  y << YAML::Key << "lag_frames" << YAML::Value << YamlNumber(run.alignment.lag_frames);
  if (run.alignment.method == TimeAlignment::kXcorr) {
    y << YAML::Key << "knee_correlation" << YAML::Value << YamlNumber(run.alignment.correlation);
  }
  y << YAML::Key << "tracked_frames" << YAML::Value << run.tracked_frames;
  y << YAML::Key << "compared_frames" << YAML::Value << run.compared_frames;
  y << YAML::Key << "mean_rmse_deg" << YAML::Value << YamlNumber(run.mean_rmse);
  y << YAML::Key << "missing_in_tracked" << YAML::Value << YAML::Flow << run.missing_in_tracked;
  y << YAML::Key << "missing_in_reference" << YAML::Value << YAML::Flow << run.missing_in_reference;
  y << YAML::Key << "loss_of_track" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "lost" << YAML::Value << run.loss.lost;
  if (run.loss.lost) {
    y << YAML::Key << "first_frame" << YAML::Value << run.loss.first_frame;
    y << YAML::Key << "first_time" << YAML::Value << YamlNumber(run.loss.first_time);
  }
  y << YAML::Key << "frames_over" << YAML::Value << run.loss.frames_over;
  y << YAML::Key << "ranges" << YAML::Value << RangesText(run.loss) << YAML::EndMap;
  if (detector) {
    y << YAML::Key << "loss_detector" << YAML::Value << YAML::BeginMap;
    y << YAML::Key << "flagged" << YAML::Value << detector->flagged;
    y << YAML::Key << "first_flagged" << YAML::Value << detector->first_flagged;
    y << YAML::Key << "reference_lost" << YAML::Value << detector->reference_lost;
    y << YAML::Key << "hits" << YAML::Value << detector->hits;
    y << YAML::Key << "misses" << YAML::Value << detector->misses;
    y << YAML::Key << "false_alarms" << YAML::Value << detector->false_alarms << YAML::EndMap;
  }
  y << YAML::Key << "joints_deg" << YAML::Value << YAML::BeginMap;
  for (const JointEvaluation& je : run.joints) EmitStatistics(y, std::string(kJointNames[je.joint]).c_str(), je.degrees);
  y << YAML::EndMap;
  if (run.pelvis) {
    EmitStatistics(y, "pelvis_distance_m", run.pelvis_distance);
    EmitStatistics(y, "pelvis_orientation_deg", run.pelvis_orientation);
  }
  y << YAML::EndMap;
}

void WriteRunRecord(const EvaluateRequest& request, const EvaluationSummary& summary,
                    const std::vector<std::string>& sha256, const fs::path& path) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "program" << YAML::Value << VersionString();
  y << YAML::Key << "options" << YAML::Value << YAML::BeginMap;
  EmitOptions(y, request.options);
  y << YAML::EndMap;
  y << YAML::Key << "pictures" << YAML::Value << static_cast<bool>(request.draw_charts);
  y << YAML::Key << "reference" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "path" << YAML::Value << summary.reference.string() << YAML::Key << "sha256" << YAML::Value
    << sha256.back() << YAML::Key << "format" << YAML::Value << summary.reference_format;
  y << YAML::Key << "missing" << YAML::Value << YAML::Flow << summary.reference_missing << YAML::EndMap;
  y << YAML::Key << "runs" << YAML::Value << YAML::BeginSeq;
  for (size_t r = 0; r < summary.runs.size(); ++r) EmitRun(y, summary.runs[r], summary.detector[r], sha256[r]);
  y << YAML::EndSeq << YAML::EndMap;
  WriteYamlAtomically(path, y);
}

// Every output into the staged folder, renamed into place together.
void WriteOutputs(const EvaluateRequest& request, EvaluationSummary* summary, const ComparedMotion& reference,
                  const std::vector<TrackedInput>& inputs, const std::vector<std::string>& sha256) {
  // The pictures' charts first: a bad chart fails before the folder is staged.
  std::vector<std::pair<std::string, LineChart>> charts;  // file name, chart
  if (request.draw_charts) {
    std::vector<const ComparedMotion*> tracked;
    for (const TrackedInput& in : inputs) tracked.push_back(&in.motion);
    charts.emplace_back("knees.png", KneeAnglesChart(reference, tracked, summary->runs));
    for (const RunEvaluation& run : summary->runs) charts.emplace_back("errors_" + run.label + ".png", JointErrorChart(run));
    for (const auto& [name, chart] : charts) ValidateLineChart(chart);
  }
  StagedOutputFolder staged(request.out_dir, /*replace=*/true, kTool);
  const fs::path& dir = staged.staging();
  auto note = [&](const std::string& name) { summary->files.push_back(name); };
  WriteFileAtomically(dir / "evaluation.md", EvaluationMarkdown(*summary));
  note("evaluation.md");
  WriteFileAtomically(dir / "evaluation.csv", EvaluationCsv(*summary));
  note("evaluation.csv");
  for (const RunEvaluation& run : summary->runs) {
    WriteErrorCurves(run, dir / ("errors_" + run.label + ".csv"));
    note("errors_" + run.label + ".csv");
  }
  if (!charts.empty()) {
    std::vector<ChartPicture> pictures;
    for (const auto& [name, chart] : charts) pictures.push_back({chart, dir / name});
    const bool drawn = request.draw_charts(pictures);
    for (const ChartPicture& p : pictures) {
      if (drawn) note(p.png.filename().string());
      note(ChartSpecPath(p.png).filename().string());
    }
  }
  WriteRunRecord(request, *summary, sha256, dir / "evaluation.yaml");
  note("evaluation.yaml");
  staged.Commit();
}

}  // namespace

void EvaluateOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("EvaluateOptions." + field + " = " + value, rule);
  };
  if (!(max_lag >= 0.0) || !std::isfinite(max_lag)) fail("max_lag", FormatDouble(max_lag), "expected >= 0 s (0: every lag)");
  if (!(min_overlap > 0.0) || !(min_overlap <= 1.0)) fail("min_overlap", FormatDouble(min_overlap), "expected in (0, 1]");
  if (!(loss_threshold > 0.0) || !(loss_threshold <= 180.0)) {
    fail("loss_threshold", FormatDouble(loss_threshold), "expected degrees in (0, 180]");
  }
  bool known = source_model == "auto";
  std::vector<std::string> names = {"auto"};
  for (const SourceModel& m : SourceModelTable()) {
    known = known || m.name == source_model;
    names.push_back(m.name);
  }
  if (!known) fail("source_model", "'" + source_model + "'", "unknown; use one of: " + Join(names));
}

void VisitFields(EvaluateOptions& o, OptionVisitor& v) {
  VisitChoice(
      v, {"align", "How tracked times meet the reference's: auto (timestamps, or xcorr where they overlap too little), "
                   "time, xcorr (cross-correlating both knees)"},
      &o.align, TimeAlignmentToString, StringToTimeAlignment, {"auto", "time", "xcorr"});
  v.Field({"max_lag", "Cross-correlation lag range, seconds: lags in [-max_lag, max_lag] (0: every lag that leaves "
                      "min_overlap of the tracked frames on the reference)"},
          &o.max_lag);
  v.Field({"min_overlap", "Share of the tracked frames that must overlap the reference in time, (0, 1]"},
          &o.min_overlap);
  v.Field({"loss_threshold", "A knee error beyond this, degrees, is a loss of track"}, &o.loss_threshold);
  v.Field({"source_model",
           "Model of .mot inputs for the knee sign: auto (legtrack's own files by their header, others by the median "
           "knee angle), gait2354, gait2392, hamner, rajagopal, lai_uhlrich, addbiomechanics, legtrack"},
          &o.source_model);
}

void VisitFields(EvaluateRequest& r, OptionVisitor& v) {
  v.Field({"out_dir", "Output folder (an earlier evaluation's is replaced)", "--out"}, &r.out_dir);
  v.Field({"reference", "Reference motion: <session>/truth/angles.csv, legtrack's .mot, or an OpenSim IK .mot",
           "--reference"},
          &r.reference);
  v.Section({"options", "The evaluation's options", "--"}, [&] { VisitFields(r.options, v); });
}

TrackedRun ParseTrackedRun(const std::string& text) {
  const size_t eq = text.find('=');
  TrackedRun run;
  if (eq != std::string::npos && eq > 0 && !fs::exists(text)) {
    run.label = text.substr(0, eq);
    run.path = text.substr(eq + 1);
    return run;
  }
  run.path = text;
  fs::path named = run.path;
  while (!named.empty() && named.filename().empty()) named = named.parent_path();  // "dir/"
  run.label = fs::is_directory(run.path) ? named.filename().string() : named.stem().string();
  return run;
}

TrackerDiagnostics ReadTrackerDiagnostics(const fs::path& path) {
  std::istringstream in(ReadFileToString(path));
  std::string line;
  int number = 0;
  std::vector<std::string> header;
  while (header.empty() && std::getline(in, line)) {
    ++number;
    if (!Trim(line).empty() && Trim(line)[0] != '#') header = SplitCsvLine(line);
  }
  for (std::string& h : header) h = Trim(h);
  auto column = [&](const char* name) {
    for (size_t c = 0; c < header.size(); ++c) {
      if (header[c] == name) return static_cast<int>(c);
    }
    return -1;
  };
  const int frame_column = column("frame"), confidence_column = column("confidence"), lost_column = column("lost");
  TrackerDiagnostics d;
  d.has_confidence = confidence_column >= 0;
  d.has_lost = lost_column >= 0;
  double sum = 0.0;
  while (std::getline(in, line)) {
    ++number;
    if (Trim(line).empty() || Trim(line)[0] == '#') continue;
    const std::vector<std::string> cells = SplitCsvLine(line);
    const std::string where = path.string() + " line " + std::to_string(number);
    if (cells.size() != header.size()) {
      ThrowInputError(where, CountOf(cells.size(), "cell") + ", the header has " + std::to_string(header.size()),
                      "Check the tracker's diagnostics file (a truncated run?)");
    }
    auto number_at = [&](int c) {
      double v = 0.0;
      if (!ParseDouble(cells[c], &v) || !std::isfinite(v)) {
        ThrowInputError(where + ", column '" + header[c] + "'", "'" + cells[c] + "' is not a number");
      }
      return v;
    };
    const int frame = frame_column >= 0 ? static_cast<int>(number_at(frame_column)) : d.rows;
    if (d.has_confidence) {
      const double c = number_at(confidence_column);
      sum += c;
      if (d.rows == 0 || c < d.min_confidence) {
        d.min_confidence = c;
        d.min_confidence_frame = frame;
      }
    }
    if (d.has_lost && number_at(lost_column) > 0.0) d.lost_frames.push_back(frame);
    ++d.rows;
  }
  if (d.rows > 0) d.mean_confidence = sum / d.rows;
  d.has_confidence = d.has_confidence && d.rows > 0;
  return d;
}

DetectorAgreement CompareDetector(const RunEvaluation& run, const TrackerDiagnostics& diagnostics) {
  const std::set<int> flagged(diagnostics.lost_frames.begin(), diagnostics.lost_frames.end());
  DetectorAgreement a;
  for (size_t i = 0; i < run.frame.size(); ++i) {
    const JointAngles& e = run.joint_error[i];
    // NaN (a knee not compared) is never over.
    const bool lost = std::abs(e(kKneeAngleR)) > run.loss_threshold || std::abs(e(kKneeAngleL)) > run.loss_threshold;
    const bool flag = flagged.count(run.frame[i]) > 0;
    ++a.compared;
    a.flagged += flag;
    a.reference_lost += lost;
    a.hits += flag && lost;
    a.misses += lost && !flag;
    a.false_alarms += flag && !lost;
    if (flag && a.first_flagged < 0) a.first_flagged = run.frame[i];
    if (lost && a.first_lost < 0) a.first_lost = run.frame[i];
  }
  return a;
}

std::string EvaluationMarkdown(const EvaluationSummary& summary) {
  std::ostringstream md;
  md << "# Evaluation\n\n";
  md << "Reference: `" << summary.reference.string() << "`, " << summary.reference_format;
  if (!summary.reference_missing.empty()) md << "; it lacks " << Join(summary.reference_missing);
  md << ". Errors are tracked - reference; offset-removed RMSE is the error's standard deviation. Written by "
     << VersionString() << ".\n\n";
  if (summary.runs.size() > 1) AppendComparison(summary, md);
  for (size_t r = 0; r < summary.runs.size(); ++r) AppendRun(summary, r, md);
  return md.str();
}

std::string EvaluationSummary::Table() const {
  std::ostringstream out;
  for (size_t r = 0; r < runs.size(); ++r) {
    const RunEvaluation& run = runs[r];
    out << run.label << ": " << CountOf(run.compared_frames, "frame") << " compared, aligned " << AlignmentText(run.alignment)
        << "\n  RMSE (deg):";
    for (const JointEvaluation& je : run.joints) out << " " << kJointNames[je.joint] << " " << Fixed(je.degrees.rmse, 2);
    out << "\n  mean over " << CountOf(run.joints.size(), "joint") << ": " << Fixed(run.mean_rmse, 2) << " deg";
    if (run.pelvis) {
      out << "; pelvis position RMSE " << Fixed(100 * run.pelvis_distance.rmse, 2) << " cm, orientation "
          << Fixed(run.pelvis_orientation.rmse, 2) << " deg";
    }
    out << "\n  loss of track: " << LossText(run) << "\n";
    if (r < detector.size() && detector[r]) out << "  the tracker's loss detector: " << DetectorText(*detector[r]) << "\n";
  }
  out << "wrote " << Join(files) << " into " << out_dir.string();
  return out.str();
}

EvaluationSummary Evaluate(const EvaluateRequest& request) {
  CheckRequest(request);  // before reading
  EvaluationSummary summary;
  summary.out_dir = request.out_dir;
  summary.reference = request.reference;
  const ComparedMotion reference = ReadComparedMotion(request.reference, request.options.source_model);
  summary.reference_format = reference.format;
  for (int j = 0; j < kNumJoints; ++j) {
    if (!reference.present[j]) {
      summary.reference_missing.push_back(std::string(kJointNames[j]) + (reference.locked[j] ? " (locked)" : ""));
    }
  }
  if (!reference.HasPelvis()) summary.reference_missing.emplace_back("the pelvis");
  std::vector<TrackedInput> inputs;
  std::vector<std::string> sha256;
  for (const TrackedRun& run : request.tracked) {
    inputs.push_back(ReadTrackedInput(run, request.options.source_model));
    sha256.push_back(Sha256OfFile(inputs.back().motion.source));
  }
  sha256.push_back(Sha256OfFile(request.reference));
  // Everything is computed (and every InputError raised) before anything is written.
  for (size_t r = 0; r < inputs.size(); ++r) {
    const ComparedMotion& tracked = inputs[r].motion;
    const Alignment alignment = AlignInTime(tracked, reference, request.options.Alignment());
    LogInfo(request.tracked[r].label + ": aligned " + AlignmentText(alignment));
    summary.runs.push_back(EvaluateRun(request.tracked[r].label, tracked, reference, alignment, request.options.loss_threshold));
    summary.diagnostics.push_back(inputs[r].diagnostics);
    summary.detector.emplace_back();
    if (inputs[r].diagnostics && inputs[r].diagnostics->has_lost) {
      summary.detector.back() = CompareDetector(summary.runs.back(), *inputs[r].diagnostics);
    }
  }
  WriteOutputs(request, &summary, reference, inputs, sha256);
  return summary;
}

}  // namespace legtrack
