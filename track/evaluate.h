// The evaluate stage (`legtrack-evaluate`): one or more tracked runs against one reference motion.
//
// Inputs: a tracked run is the tracker's output folder (its angles.csv, model/motion_io.h layout, and
// diagnostics.csv when there is one: its frame, confidence and lost columns, others ignored) or a motion
// file (an angles CSV or a .mot, e.g. another system's result); the reference is simulate's true
// angles (<session>/truth/angles.csv), legtrack's own .mot (legtrack-convert from markers recorded
// alongside) or a foreign OpenSim IK .mot (names and knee sign through prior/training_set.h's table).
// The comparison itself: track/motion_compare.h.
//
// Outputs in DIR (one staged folder, core/output_transaction.h StagedOutputFolder: written whole or
// not at all; an earlier evaluation's folder is replaced, any other folder with files refused):
//   evaluation.md       per run a Markdown table: per joint RMSE, maximum, bias, offset-removed RMSE
//                       (degrees), the mean over the joints, pelvis errors, the lag, the loss of track
//                       and how the tracker's own loss detector agrees with it
//   evaluation.csv      one row per run x quantity (the joints in degrees, the pelvis in metres/degrees)
//   errors_<label>.csv  per compared frame: frame, time, reference time, each joint's error (deg),
//                       the pelvis distance (m) and orientation error (deg)
//   knees.png           the paper's figure 5: both knees over time, the reference and every run
//   errors_<label>.png  the per-joint error curves, the frames lost shaded
//   <picture>.chart.yaml  beside each picture, the chart it draws (render/chart.h spec: the data
//                       behind it; legtrack-plot redraws it)
//   evaluation.yaml     the program version, the resolved options, the inputs and each run's figures
// (the pictures and their specs only with EvaluateRequest::draw_charts).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "render/chart.h"
#include "track/motion_compare.h"

namespace legtrack {

struct EvaluateOptions {
  // How tracked times meet the reference's: auto (default: by timestamps unless they overlap on less
  // than min_overlap of the tracked frames, then xcorr), time, xcorr (the knees' cross-correlation).
  TimeAlignment align = TimeAlignment::kAuto;
  // The cross-correlation's lag range, seconds (>= 0, shorter than the data); 0 (default): every lag
  // leaving min_overlap of the tracked frames on the reference.
  double max_lag = 0.0;
  // The share of tracked frames that must overlap the reference, in (0, 1]. Default 0.5.
  double min_overlap = 0.5;
  // A knee error beyond this, degrees (> 0, <= 180), is a loss of track. Default 15, the threshold
  // the validation figures use (docs/VALIDATION.md).
  double loss_threshold = 15.0;
  // The model of .mot inputs for the knee sign (prior/training_set.h SourceModelTable()): auto
  // (default: legtrack's own files by their header, others by the median knee angle) or a name.
  std::string source_model = "auto";
  // InputError naming the field (EvaluateOptions.<field> = <value>: <rule>).
  void Validate() const;

  AlignmentOptions Alignment() const { return {align, max_lag, min_overlap}; }
};

class OptionVisitor;
void VisitFields(EvaluateOptions& options, OptionVisitor& visit);

// One tracked run: its label (names its files; letters, digits, '_', '-', '.') and its folder or file.
struct TrackedRun {
  std::string label;
  std::filesystem::path path;
};
// "LABEL=PATH" or "PATH" (label: the folder's name or the file's stem). An existing path that holds
// '=' is taken whole.
TrackedRun ParseTrackedRun(const std::string& text);

struct EvaluateRequest {
  std::vector<TrackedRun> tracked;  // one or more, labels distinct
  std::filesystem::path reference;  // the reference motion file
  std::filesystem::path out_dir;    // the output folder (required)
  EvaluateOptions options;
  // Draws charts into their PNG files and keeps each chart's spec beside; returns whether they were
  // drawn (legtrack-evaluate passes render/chart_plot.h PlotLineCharts, legtrack-plot). Empty: no
  // pictures.
  std::function<bool(const std::vector<ChartPicture>&)> draw_charts;
};

// The request's fields (core/option_fields.h): out_dir, reference and the options (their keys
// without a section prefix); the tracked runs are the caller's.
void VisitFields(EvaluateRequest& request, OptionVisitor& visit);

// What diagnostics.csv of a tracked folder said (only its frame, confidence and lost columns).
struct TrackerDiagnostics {
  int rows = 0;
  bool has_confidence = false;
  double mean_confidence = 0.0;
  double min_confidence = 0.0;
  int min_confidence_frame = -1;
  bool has_lost = false;
  std::vector<int> lost_frames;  // the frames the tracker flagged as lost (track/tracker.h)
};

// The tracker's own loss detector (diagnostics.csv's `lost`) against the loss the reference shows (a
// knee off by more than the loss threshold), over the compared frames.
struct DetectorAgreement {
  int compared = 0;
  int flagged = 0;         // frames the tracker flagged
  int reference_lost = 0;  // frames lost against the reference
  int hits = 0;            // both
  int misses = 0;          // lost, not flagged
  int false_alarms = 0;    // flagged, not lost
  int first_flagged = -1;  // frame number, -1: none
  int first_lost = -1;
};
DetectorAgreement CompareDetector(const RunEvaluation& run, const TrackerDiagnostics& diagnostics);

// Reads diagnostics.csv: the header names the columns (any order, extra ones ignored, quoted cells
// allowed); `frame`, `confidence` and `lost` are read where present. InputError naming the file, line and
// column for a cell of those that is not a number, or a row of another number of cells.
TrackerDiagnostics ReadTrackerDiagnostics(const std::filesystem::path& path);

struct EvaluationSummary {
  std::filesystem::path out_dir;
  std::filesystem::path reference;
  std::string reference_format;
  std::vector<std::string> reference_missing;  // joints the reference lacks or locks
  std::vector<RunEvaluation> runs;
  std::vector<std::optional<TrackerDiagnostics>> diagnostics;  // per run, when its folder has diagnostics.csv
  std::vector<std::optional<DetectorAgreement>> detector;      // per run, when its diagnostics have `lost`
  std::vector<std::string> files;                              // written into out_dir, by name

  // The terminal's table: per run the alignment, the RMSE per joint, the mean, the pelvis, the loss.
  std::string Table() const;
};

// Checks the request (a tracked run and a reference given, labels valid and distinct, the options,
// the output folder: CheckOutputFolder, not another program's folder) before reading; reads every
// input (InputError, nothing written, for a missing file, a folder without angles.csv, no overlap in
// time, no joint in common, a lag range longer than the data); aligns and compares each run; then
// writes the outputs above into one staged folder.
EvaluationSummary Evaluate(const EvaluateRequest& request);

// The text of evaluation.md (for tests and callers that write elsewhere).
std::string EvaluationMarkdown(const EvaluationSummary& summary);

}  // namespace legtrack
