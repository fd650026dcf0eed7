#include "capture/convert.h"

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "capture/convert_charts.h"
#include "capture/marker_kinematics.h"
#include "capture/osim_model.h"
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
#include "model/model_io.h"
#include "model/motion_io.h"
#include "prior/prior_file.h"

namespace legtrack {

std::string LumbarChoice::BriefReport() const {
  return std::string("lumbar joint ") + (free ? "free" : "locked") + ": " + reason;
}

void ConvertOptions::Validate() const {
  if (out_dir.empty()) {
    ThrowInputError("convert.out_dir = \"\"", "an output folder is required",
                    "Name the folder the angles, marker errors, pictures and prior go to (legtrack-convert --out DIR)");
  }
  scaling.Validate();
  ik.Validate();
  training.Validate();
  kernel_width.Validate();
  if (sigma_rule == SigmaRule::kFixed) {
    ThrowInputError("convert.sigma_rule = " + SigmaRuleToString(sigma_rule), "a fixed sigma is not offered here",
                    "Use legtrack-prior build --sigma-rule fixed on training.csv");
  }
  if (reference_model != "auto" &&
      std::none_of(SourceModelTable().begin(), SourceModelTable().end(),
                   [&](const SourceModel& m) { return m.name == reference_model; })) {
    std::vector<std::string> known = {"auto"};
    for (const SourceModel& m : SourceModelTable()) known.push_back(m.name);
    ThrowInputError("convert.reference_model = '" + reference_model + "'",
                    "unknown knee-sign model of the references (--reference-model)", "Known: " + Join(known));
  }
  for (const std::string& name : added_set_markers) {
    if (Trim(name).empty()) ThrowInputError("convert.added_set_markers = '" + name + "'", "a marker name is empty");
  }
}

void VisitFields(ConvertOptions& o, OptionVisitor& v) {
  // The marker set's name or file, "auto" for none (found from each recording's marker names).
  VisitChoice(v,
              {"marker_set",
               "Shipped marker set name (--list-marker-sets prints them) or YAML file (default: found from the "
               "trial's marker names)"},
              &o.marker_set, [](const std::string& set) { return set.empty() ? std::string("auto") : set; },
              [](const std::string& name, const std::string&) { return name == "auto" ? std::string() : name; });
  v.Field({"ik_setup",
           "OpenSim IK setup (.xml) whose marker task weights replace the marker set's (to compare with the IK it "
           "ran)"},
          &o.ik_setup);
  v.Section({"read", "How the marker files are read", kNoFlag}, [&] { VisitFields(o.read, v); });
  v.Section({"scaling", "Scaling from the static trial", "--"}, [&] { VisitFields(o.scaling, v); });
  v.Section({"ik", "Inverse kinematics of the trials", "--"}, [&] { VisitFields(o.ik, v); });
  v.Field({"exclude_tracking_markers", "Leave the marker set's tracking markers out of the fit", kNoFlag},
          &o.exclude_tracking_markers);
  v.Field({"training_sample_rate",
           "Sample rate of training.csv and the prior: every trial is resampled to it, Hz", "--rate"},
          &o.training.sample_rate);
  v.Field({"training_joints", "Joints of the training set (default: all)", kNoFlag}, &o.training.joints);
  v.Field({"training_locked_range", "A joint whose range is below this is reported as locked, radians", kNoFlag},
          &o.training.locked_range);
  VisitChoice(v, {"sigma_rule", "Kernel-width rule of the prior", kNoFlag}, &o.sigma_rule, SigmaRuleToString,
              StringToSigmaRule, SigmaRuleNames());
  v.Section({"kernel_width", "The prior's kernel width", kNoFlag}, [&] { VisitFields(o.kernel_width, v); });
  v.Field({"write_prior", "Write angles and marker errors only (no training.csv / prior.yaml)", "!--no-prior"},
          &o.write_prior);
  v.Field({"reference_model",
           "Knee sign of the references: auto (legtrack's own .mot by its header, otherwise negative in flexion when "
           "the median knee angle is below -5 deg), or the model: gait2354, gait2392, hamner (negative), rajagopal, "
           "lai_uhlrich, addbiomechanics, legtrack (positive)"},
          &o.reference_model);
  v.Field({"added_set_markers", "Model markers added to the marker set", kNoFlag}, &o.added_set_markers);
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The first frame that shows every marker the static scaling needs, as a one-frame recording.
MarkerRecording FirstCompleteFrame(const MarkerRecording& trial, const MarkerSet& set) {
  const MarkerSetMatch match = MatchMarkerSet(set, trial, TrialKind::kDynamic);
  std::set<std::string> needed;
  for (const auto& [role, marker] : set.landmarks) {
    if (role.find("medial") != std::string::npos || role.find("centre") != std::string::npos) continue;
    needed.insert(marker);
  }
  int best = -1, best_count = -1;
  std::set<std::string> seen;  // the needed landmarks valid in some frame, for the error below
  for (int f = 0; f < trial.NumFrames(); ++f) {
    bool ok = true;
    int count = 0;
    for (size_t i = 0; i < set.markers.size(); ++i) {
      const int index = match.recording_index[i];
      const bool valid = index >= 0 && trial.IsValid(f, index);
      count += valid;
      if (!valid && needed.count(set.markers[i].name)) ok = false;
      if (valid && needed.count(set.markers[i].name)) seen.insert(set.markers[i].name);
    }
    if (ok && count > best_count) {
      best = f;
      best_count = count;
      // Prefer the first such frame that also shows the medial markers / joint centres: keep looking
      // only while the count can still grow.
      if (count == match.num_matched) break;
    }
  }
  if (best < 0) {
    // Which landmarks: those the trial never shows (often the static-only ones, e.g. epicondyles).
    std::vector<std::string> never;
    for (const std::string& marker : needed) {
      if (!seen.count(marker)) never.push_back(marker);
    }
    ThrowInputError(trial.source().string(),
                    "no frame shows every landmark of set '" + set.name + "' (" +
                        (never.empty() ? std::string("each is seen, but never all in one frame")
                                       : "never in this trial: " + Join(never)) +
                        ")",
                    "Give a static trial with --static");
  }
  MarkerRecording one(trial.marker_names(), trial.frame_rate(), 1, trial.source());
  for (int m = 0; m < trial.NumMarkers(); ++m) one.SetPosition(0, m, trial.Position(best, m));
  one.SetTime(0, 0.0);
  return one;
}

std::string Stem(const std::filesystem::path& p) { return p.stem().string(); }

std::string Millimetres(double metres, int precision = 1) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(precision) << 1000.0 * metres;
  return s.str();
}

// Reads and checks a trial's reference (before anything is solved: a bad reference fails early), the
// file read once: `sha256` receives the SHA-256 of the text parsed.
OpenSimStorage ReadReference(const std::filesystem::path& path, std::string* sha256) {
  const std::string text = ReadFileToString(path);  // InputError naming the file when missing
  *sha256 = Sha256OfBytes(text);
  OpenSimStorage storage = ParseOpenSimStorage(text, path);  // InputError naming the file when malformed
  if (storage.ColumnIndex("time") < 0) {
    ThrowInputError(path.string(), "no 'time' column", "Give an OpenSim motion (.mot/.sto) whose first column is time");
  }
  if (storage.rows.empty()) ThrowInputError(path.string(), "has no rows", "Give the reference angles of the trial");
  const int time_column = storage.ColumnIndex("time");
  for (size_t i = 1; i < storage.rows.size(); ++i) {
    const double before = storage.rows[i - 1][time_column], now = storage.rows[i][time_column];
    if (now > before) continue;
    const bool lines = storage.line_numbers.size() == storage.rows.size();
    ThrowInputError(path.string() + (lines ? " line " + std::to_string(storage.line_numbers[i]) : std::string()),
                    "time " + FormatDouble(now) + " s does not follow the time " + FormatDouble(before) + " s of " +
                        (lines ? "line " + std::to_string(storage.line_numbers[i - 1]) : std::string("the row before")) +
                        " (" + (now == before ? "repeated" : "running backwards") + ")",
                    "The time column must increase from row to row");
  }
  bool any = false;
  for (int j = 0; j < kNumJoints; ++j) any = any || storage.ColumnIndex(std::string(kJointNames[j])) >= 0;
  if (!any) {
    std::vector<std::string> ours(kJointNames.begin(), kJointNames.end());
    ThrowInputError(path.string(),
                    "has none of the joint columns compared (" + Join(ours) + "); its columns: " +
                        Join(storage.column_labels),
                    "Give the trial's OpenSim inverse kinematics output (.mot), whose coordinates carry OpenSim's "
                    "names");
  }
  return storage;
}

// A trial none of whose set's markers moves further than this (the diagonal of its box over the
// trial) is reported as looking static: a standing trial moves its markers by millimetres (body sway),
// a step of walking moves a foot by more than 0.5 m, and a treadmill trial's feet as much.
constexpr double kStaticLookingExtent = 0.05;  // m

// The largest such diagonal over the set's markers in the recording (0 when none is valid twice).
double LargestMarkerExtent(const MarkerRecording& recording, const MarkerSet& set) {
  double largest = 0;
  for (const MarkerSetEntry& e : set.markers) {
    const int column = recording.MarkerIndex(e.name);
    if (column < 0) continue;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (int f = 0; f < recording.NumFrames(); ++f) {
      if (!recording.IsValid(f, column)) continue;
      lo = lo.cwiseMin(recording.Position(f, column));
      hi = hi.cwiseMax(recording.Position(f, column));
    }
    if ((hi.array() >= lo.array()).all()) largest = std::max(largest, (hi - lo).norm());
  }
  return largest;
}

// A person's marker set in one frame spans (the diagonal of the box around the set's markers seen in
// that frame) about 1 m standing with a lower-body set (pelvis to toes), 0.5 m for a small child, 2-2.5
// m with the arms raised: a recording whose typical frame spans less than kMinBodyExtent or more than
// kMaxBodyExtent is in another unit than it says (a factor of 10 or more: metres labelled mm, mm
// labelled m, cm labelled mm, ...).
constexpr double kMinBodyExtent = 0.25;  // m
constexpr double kMaxBodyExtent = 4.0;   // m
constexpr double kBodyExtentQuantile = 0.9;  // of the frames: robust to frames with part of the body out of view

// The kBodyExtentQuantile quantile over frames (with at least 3 of the set's markers valid) of the
// frame's extent; 0 with no such frame. `frames` receives how many frames counted.
double TypicalFrameExtent(const MarkerRecording& recording, const MarkerSet& set, int* frames) {
  std::vector<int> columns;
  for (const MarkerSetEntry& e : set.markers) {
    const int column = recording.MarkerIndex(e.name);
    if (column >= 0) columns.push_back(column);
  }
  std::vector<double> extents;
  for (int f = 0; f < recording.NumFrames(); ++f) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    int valid = 0;
    for (const int column : columns) {
      if (!recording.IsValid(f, column)) continue;
      lo = lo.cwiseMin(recording.Position(f, column));
      hi = hi.cwiseMax(recording.Position(f, column));
      ++valid;
    }
    if (valid >= 3) extents.push_back((hi - lo).norm());
  }
  *frames = static_cast<int>(extents.size());
  if (extents.empty()) return 0.0;
  const size_t k = std::min(extents.size() - 1, static_cast<size_t>(kBodyExtentQuantile * extents.size()));
  std::nth_element(extents.begin(), extents.begin() + static_cast<std::ptrdiff_t>(k), extents.end());
  return extents[k];
}

std::string Metres(double metres) {
  std::ostringstream s;
  if (metres < 0.1) {
    s << std::fixed << std::setprecision(2) << 1000.0 * metres << " mm";
  } else {
    s << std::fixed << std::setprecision(2) << metres << " m";
  }
  return s.str();
}

// InputError when the recording's markers of `set` are far too small or too large for a person in
// the unit the file states (kMinBodyExtent, kMaxBodyExtent), naming what was measured, the unit the
// numbers are probably in and where the file states its unit.
void CheckBodySize(const MarkerRecording& recording, const MarkerSet& set) {
  int frames = 0;
  const double extent = TypicalFrameExtent(recording, set, &frames);
  if (frames == 0 || (extent >= kMinBodyExtent && extent <= kMaxBodyExtent)) return;
  const LengthUnit stated = recording.source_units();
  // The unit that puts the extent nearest 1 m within the plausible range, if one does.
  std::optional<LengthUnit> likely;
  double best = std::numeric_limits<double>::infinity();
  for (const LengthUnit u : {LengthUnit::kMillimetre, LengthUnit::kCentimetre, LengthUnit::kMetre}) {
    const double scaled = extent * MetresPerUnit(u) / MetresPerUnit(stated);
    if (u == stated || scaled < kMinBodyExtent || scaled > kMaxBodyExtent) continue;
    if (std::abs(std::log(scaled)) < best) {
      best = std::abs(std::log(scaled));
      likely = u;
    }
  }
  const std::string unit = LengthUnitToString(stated);
  const bool trc = recording.source_format() == RecordingFormat::kTrc;
  const bool c3d = recording.source_format() == RecordingFormat::kC3d;
  const std::string where_stated = trc ? "Units " + unit + " on line 3" : c3d ? "POINT:UNITS " + unit : "units " + unit;
  std::string problem = "the markers of set '" + set.name + "' span " + Metres(extent) +
                        " in a typical frame (the diagonal of the box around them, " +
                        std::to_string(static_cast<int>(100 * kBodyExtentQuantile)) + "th percentile over " +
                        CountOf(frames, "frame") + ", read in the file's " + where_stated + "), where a person's markers span " +
                        Metres(kMinBodyExtent) + " to " + Metres(kMaxBodyExtent) + ": the stated unit is probably wrong";
  std::string hint;
  if (likely) {
    const std::string right = LengthUnitToString(*likely);
    problem += " (in " + right + " they span " + Metres(extent * MetresPerUnit(*likely) / MetresPerUnit(stated)) + ")";
    hint = trc   ? "If the numbers are in " + right + ", change Units on line 3 of the file from " + unit + " to " + right
           : c3d ? "If the numbers are in " + right + ", correct the file's POINT:UNITS (" + unit + ") to " + right
                 : "Give the recording in " + right;
  } else {
    hint = "Check the file's unit and that its markers are a person's";
  }
  ThrowInputError(recording.source().string(), problem, hint);
}

// The knee sign of a reference. ConvertOptions::reference_model named, or "auto" on a file legtrack
// wrote: the SourceModelTable() entry (ResolveSourceModel). "auto" on another program's file: negative
// in flexion when the median knee angle is below -5 degrees (GuessKneeSign, ResolveSourceModel's rule,
// prior/training_set.h), labelled by what was measured rather than by a model's name (a Hamner file is
// no gait2354 one), and logged naming convert's own option.

struct ReferenceKneeSign {
  bool negative = false;
  std::string label;  // for the table and convert.yaml: "<model>", or "auto: negative in flexion, ..."
};

ReferenceKneeSign ResolveReferenceKneeSign(const OpenSimStorage& reference, const std::string& reference_model) {
  ReferenceKneeSign out;
  if (reference_model != "auto" || reference.WrittenByLegtrack()) {
    const SourceModel& source = ResolveSourceModel(reference, reference_model);  // logs nothing for these
    out.label = source.name;
    out.negative = source.knee_flexion_negative;
    return out;
  }
  const std::optional<KneeSignGuess> guess = GuessKneeSign(reference);
  if (!guess) {
    out.label = "auto: no knee column";
    return out;
  }
  const double median = guess->median_knee;
  out.negative = guess->negative;
  std::ostringstream degrees;
  degrees << std::fixed << std::setprecision(1) << median * 180.0 / M_PI;
  const std::string sign = out.negative ? "negative" : "positive";
  out.label = "auto: " + sign + " in flexion, median knee angle " + degrees.str() + " deg";
  LogInfo(reference.source.string() + ": knee flexion taken as " + sign + " (median knee angle " + degrees.str() +
          " deg); name the reference's model with --reference-model to override");
  return out;
}

// The trial's marker set: the one given (ConvertOptions::marker_set, read once by the caller; null
// when none is named), which must match the recording, else the shipped set the recording matches.
MarkerSet MarkerSetOfTrial(const MarkerRecording& recording, const MarkerSet* given_set) {
  if (given_set == nullptr) return SelectMarkerSet(BuiltinMarkerSets(), recording, TrialKind::kDynamic);
  const MarkerSetMatch match = MatchMarkerSet(*given_set, recording, TrialKind::kDynamic);
  if (!match.complete()) SelectMarkerSet({*given_set}, recording, TrialKind::kDynamic);  // throws, listing
  return *given_set;
}

// The recordings' size against a person's in their stated unit, and a note when the trial looks static.
void CheckTrialRecordings(const ConvertTrialInput& input, const MarkerSet& set) {
  const MarkerRecording& recording = input.recording;
  CheckBodySize(recording, set);  // before the static-looking note: a wrong unit looks static
  if (input.static_recording) CheckBodySize(*input.static_recording, set);
  if (recording.NumFrames() <= 1) return;
  const double extent = LargestMarkerExtent(recording, set);
  if (extent < kStaticLookingExtent) {
    LogWarning(input.files.trial.string() + ": none of its markers moves more than " + Millimetres(extent) +
               " mm over its " + CountOf(recording.NumFrames(), "frame") +
               ": it looks like a static (standing) trial. A static trial belongs to --static; converted as a trial "
               "it teaches the prior the standing pose only");
  }
}

// ConvertOptions::added_set_markers added to the set, on the segment the given model carries each.
void AddModelMarkersToSet(const std::vector<std::string>& names, const LegModel* model, MarkerSet* set) {
  if (names.empty()) return;
  if (model == nullptr) ThrowInputError("added_set_markers", "need a given model (--model) to place them");
  for (const std::string& name : names) {
    const int m = model->MarkerIndex(name);
    if (m < 0) ThrowInputError("added_set_markers", "the model has no marker '" + name + "'");
    if (set->EntryIndex(name) >= 0) continue;
    MarkerSetEntry e;
    e.name = name;
    e.segment = model->segment_name(model->marker_segment(m));
    e.optional = true;
    set->markers.push_back(e);
  }
}

// The IK setup's weights on the set; its tasks on markers the set lacks logged once per set (`logged`).
void ApplyIkSetup(const OsimIkSetup& setup, const std::filesystem::path& setup_file, std::set<std::string>* logged,
                  MarkerSet* set) {
  std::vector<std::string> unmatched;
  *set = WithOsimIkWeights(*set, setup, &unmatched);
  if (!unmatched.empty() && logged->insert(set->name).second) {
    LogInfo(setup_file.string() + ": tasks on markers not in set '" + set->name + "' (not fitted): " + Join(unmatched));
  }
}

// The subject scaled from the static trial, or without one from the trial's first complete frame.
SubjectScaling ScaleForTrial(const ConvertTrialInput& input, const MarkerSet& set, const ScalingOptions& options) {
  const MarkerRecording& recording = input.recording;
  if (input.static_recording) {
    return ScaleSubject(*input.static_recording, set, options, &recording);  // functional: SCoRE over the trial
  }
  const MarkerRecording frame = FirstCompleteFrame(recording, set);
  SubjectScaling scaling = ScaleSubject(frame, set, options, &recording);
  scaling.summary.warnings.push_back("no static trial: scaled from one frame of the trial itself");
  return scaling;
}

// The trial's IK options: with exclude_tracking_markers, the set's tracking markers left out of the fit.
InverseKinematicsOptions IkOptionsForSet(const ConvertOptions& options, const MarkerSet& set) {
  InverseKinematicsOptions ik = options.ik;
  if (!options.exclude_tracking_markers) return ik;
  const size_t before = ik.excluded_markers.size();
  for (const MarkerSetEntry& e : set.markers) {
    if (e.tracking) ik.excluded_markers.push_back(e.name);
  }
  if (ik.excluded_markers.size() == before) {
    ThrowInputError("marker set '" + set.name + "' (" + set.source.string() + ")",
                    "marks no tracking marker, so there is nothing to leave out of the fit "
                    "(exclude_tracking_markers, legtrack-convert --addbio-ik without --model)",
                    "Mark the cluster markers `tracking: true` in the set's YAML (capture/marker_set.h), or "
                    "give --model FILE.osim, whose <fixed>false</fixed> markers are the tracking ones");
  }
  return ik;
}

// InputError when no frame of the trial could be solved: nothing to write for it, said here rather
// than by a run that exits 0 (or as a reference's fault).
void CheckSomeFrameSolved(const IkTrialResult& ik, const std::filesystem::path& trial) {
  if (ik.summary.num_frames == 0 || ik.summary.num_flagged != ik.summary.num_frames) return;
  FlagReasonSummary why = SummarizeFlagReasons(ik);
  why.trial = trial.filename().string();
  ThrowInputError(trial.string(), "no frame could be solved (" + why.BriefReport(2) + ")",
                  "Nothing was written. Remove the cause named and run again");
}

// The comparison with the trial's reference; InputError when no reference row falls within an
// unflagged frame.
void CompareWithReference(ConvertedTrial* out) {
  const ConvertTrial& trial = out->input;
  out->reference_comparison = CompareWithStorage(out->ik, *out->reference, out->reference_knee_flexion_negative);
  if (std::any_of(out->reference_comparison.begin(), out->reference_comparison.end(),
                  [](const JointComparison& c) { return c.num_samples > 0; })) {
    return;
  }
  const int time_column = out->reference->ColumnIndex("time");
  const auto& rows = out->reference->rows;
  const IkTrialResult& ik = out->ik;
  ThrowInputError(trial.reference.string(),
                  "no row's time (" + FormatDouble(rows.front()[time_column]) + "-" +
                      FormatDouble(rows.back()[time_column]) + " s) falls within an unflagged frame of " +
                      trial.trial.string() + " (" + FormatDouble(ik.times.front()) + "-" +
                      FormatDouble(ik.times.back()) + " s" +
                      (ik.summary.num_flagged > 0 ? ", " + std::to_string(ik.summary.num_flagged) + " of its " +
                                                        CountOf(ik.summary.num_frames, "frame") + " flagged"
                                                  : std::string()) +
                      ")",
                  "Give the reference of this trial, in the trial's time (OpenSim IK keeps the marker file's "
                  "time column)");
}

// What every trial of a run shares, read once: the IK setup and the marker set named (each empty
// when not named), and the marker sets whose unmatched setup tasks were logged.
struct SharedTrialInputs {
  std::optional<OsimIkSetup> setup;
  std::optional<MarkerSet> given_set;
  std::set<std::string> logged;
};

SharedTrialInputs ReadSharedTrialInputs(const ConvertOptions& options) {
  SharedTrialInputs shared;
  if (!options.ik_setup.empty()) shared.setup = ReadOsimIkSetup(options.ik_setup);
  if (!options.marker_set.empty()) shared.given_set = LoadMarkerSet(options.marker_set);
  return shared;
}

// ConvertOneTrial with what the trials share read once by the caller.
ConvertedTrial ConvertTrialWithShared(const ConvertTrialInput& input, const ConvertOptions& options,
                                      SharedTrialInputs* shared, const LegModel* model,
                                      const MarkerKinematics* kinematics) {
  LEGTRACK_CHECK(kinematics == nullptr || model != nullptr) << "marker kinematics need the model they belong to";
  const ConvertTrial& trial = input.files;
  LEGTRACK_CHECK(trial.reference.empty() == !input.reference && trial.static_trial.empty() == !input.static_recording)
      << trial.trial.string() << ": the files read do not match the files named";
  ConvertedTrial out;
  out.input = trial;
  if (input.reference) {
    const ReferenceKneeSign sign = ResolveReferenceKneeSign(*input.reference, options.reference_model);
    out.reference_model = sign.label;
    out.reference_knee_flexion_negative = sign.negative;
    out.reference = *input.reference;
  }
  out.marker_set = MarkerSetOfTrial(input.recording, shared->given_set ? &*shared->given_set : nullptr);
  CheckTrialRecordings(input, out.marker_set);
  AddModelMarkersToSet(options.added_set_markers, model, &out.marker_set);
  if (shared->setup) ApplyIkSetup(*shared->setup, options.ik_setup, &shared->logged, &out.marker_set);
  const LegModel* ik_model = model;
  if (ik_model == nullptr) {
    out.scaling = ScaleForTrial(input, out.marker_set, options.scaling);
    ik_model = &out.scaling->model;
  }
  const InverseKinematicsOptions ik_options = IkOptionsForSet(options, out.marker_set);
  out.ik = SolveTrial(*ik_model, out.marker_set, input.recording, ik_options, kinematics);
  CheckSomeFrameSolved(out.ik, trial.trial);
  if (out.reference) CompareWithReference(&out);
  return out;
}

// Runs of frames as two keys of the current map: frame_ranges and time_ranges, [first, last] each.
void EmitFrameRuns(const FrameRuns& runs, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::Key << "frame_ranges" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& [first, last] : runs.frames) y << YAML::Flow << YAML::BeginSeq << first << last << YAML::EndSeq;
  y << YAML::EndSeq;
  y << YAML::Key << "time_ranges" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& [first, last] : runs.times) y << YAML::Flow << YAML::BeginSeq << YamlNumber(first) << YamlNumber(last) << YAML::EndSeq;
  y << YAML::EndSeq;
}

// The resolved options of a RunConvert as the `options` map of convert.yaml: the declared options
// (VisitFields: every option that changes the angles, the training set or the prior; not the subject
// mesh's resolution, which changes only the .ply), then what the run was given: the IK setup's hash,
// whether pictures were drawn, the model and IK kinematics, an .osim chain's file, and the lumbar choice.
void EmitConvertOptions(const ConvertOptions& options, const OsimIkSetup* setup, const LegModel* model,
                        const MarkerKinematics* kinematics, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::BeginMap;
  EmitOptions(y, options);
  if (setup != nullptr) y << YAML::Key << "ik_setup_sha256" << YAML::Value << setup->sha256;
  y << YAML::Key << "pictures" << YAML::Value << static_cast<bool>(options.draw_charts);
  y << YAML::Key << "model" << YAML::Value << (model ? model->name() : std::string("scaled from static trials"));
  y << YAML::Key << "ik_kinematics" << YAML::Value
    << (kinematics ? kinematics->Describe() : std::string("leg model twist chain"));
  // An .osim's chain: the file and how its functions were read (they change the angles).
  if (const auto* osim = dynamic_cast<const OsimChainKinematics*>(kinematics)) {
    y << YAML::Key << "osim" << YAML::Value << YAML::BeginMap;
    y << YAML::Key << "file" << YAML::Value << osim->file();
    y << YAML::Key << "sha256" << YAML::Value << osim->sha256();
    y << YAML::Key << "function_reading" << YAML::Value << OsimFunctionReadingToString(osim->function_reading());
    y << YAML::Key << "extra_coordinates" << YAML::Value << YAML::Flow << osim->extra_coordinate_names();
    y << YAML::EndMap;
  }
  y << YAML::Key << "lumbar" << YAML::Value;
  if (options.lumbar) {
    y << YAML::BeginMap;
    y << YAML::Key << "free" << YAML::Value << options.lumbar->free;
    y << YAML::Key << "reason" << YAML::Value << options.lumbar->reason;
    y << YAML::EndMap;
  } else {
    y << YAML::Null;
  }
  y << YAML::EndMap;
}

}  // namespace

std::vector<ConvertTrialInput> ReadConvertTrials(const std::vector<ConvertTrial>& trials,
                                                 const RecordingReadOptions& read) {
  std::vector<ConvertTrialInput> inputs;
  // Each static trial read once, with the SHA-256 of the bytes parsed.
  struct StaticRead {
    std::shared_ptr<const MarkerRecording> recording;
    std::string sha256;
  };
  std::map<std::filesystem::path, StaticRead> statics;
  for (const ConvertTrial& t : trials) {
    ConvertTrialInput in;
    in.files = t;
    // Every hash is of the bytes the reader parsed (no second read of the file).
    if (!t.reference.empty()) in.reference = ReadReference(t.reference, &in.reference_sha256);
    in.recording = ReadMarkerRecording(t.trial, read, &in.sha256);
    if (!t.static_trial.empty()) {
      StaticRead& shared = statics[t.static_trial.lexically_normal()];
      if (!shared.recording) {
        shared.recording =
            std::make_shared<const MarkerRecording>(ReadMarkerRecording(t.static_trial, read, &shared.sha256));
      }
      in.static_recording = shared.recording;
      in.static_sha256 = shared.sha256;
    }
    inputs.push_back(std::move(in));
  }
  return inputs;
}

ConvertedTrial ConvertOneTrial(const ConvertTrialInput& trial, const ConvertOptions& options, const LegModel* model,
                               const MarkerKinematics* kinematics) {
  SharedTrialInputs shared = ReadSharedTrialInputs(options);
  return ConvertTrialWithShared(trial, options, &shared, model, kinematics);
}

ConvertedTrial ConvertOneTrial(const ConvertTrial& trial, const ConvertOptions& options, const LegModel* model,
                               const MarkerKinematics* kinematics) {
  const std::vector<ConvertTrialInput> input = ReadConvertTrials({trial}, options.read);
  return ConvertOneTrial(input.front(), options, model, kinematics);
}

std::string ConvertSummary::Table() const {
  std::ostringstream s;
  // The name columns as wide as their longest entry and a space (at least 28 and 18).
  int trial_width = 28, set_width = 18;
  for (const ConvertTrialSummary& t : trials) {
    trial_width = std::max(trial_width, static_cast<int>(t.trial.size()) + 1);
    set_width = std::max(set_width, static_cast<int>(t.marker_set.size()) + 1);
  }
  s << std::left << std::setw(trial_width) << "trial" << std::setw(set_width) << "marker set" << std::right << std::setw(7) << "frames"
    << std::setw(8) << "flagged" << std::setw(9) << "rejected" << std::setw(10) << "rms mm" << std::setw(10) << "worst mm" << std::setw(9) << "max mm"
    << std::setw(10) << "excl rms" << std::setw(10) << "excl max"
    << std::setw(12) << "static rms" << std::setw(11) << "static max" << std::setw(9) << "samples" << std::setw(9)
    << "frames/s" << "\n";
  for (const ConvertTrialSummary& t : trials) {
    // The static columns for a --static trial only: scaled from the trial's own first complete frame,
    // the fit of that one frame says nothing (its summary stays in convert.yaml).
    const bool static_fit = t.scaling && !t.static_trial.empty();
    s << std::left << std::setw(trial_width) << t.trial << std::setw(set_width) << t.marker_set << std::right << std::setw(7)
      << t.ik.num_frames << std::setw(8) << t.ik.num_flagged << std::setw(9) << t.ik.num_rejected_samples
      << std::setw(10) << Millimetres(t.ik.mean_rms_error)
      << std::setw(10) << Millimetres(t.ik.max_rms_error) << std::setw(9) << Millimetres(t.ik.max_error)
      << std::setw(10) << (t.ik.num_excluded_markers ? Millimetres(t.ik.excluded_mean_rms_error) : "-")
      << std::setw(10) << (t.ik.num_excluded_markers ? Millimetres(t.ik.excluded_max_error) : "-")
      << std::setw(12) << (static_fit ? Millimetres(t.scaling->static_rms_error) : "-") << std::setw(11)
      << (static_fit ? Millimetres(t.scaling->static_max_error) : "-") << std::setw(9)
      << (prior_written ? std::to_string(t.num_training_samples) : std::string("-"))
      << std::setw(9) << static_cast<int>(t.ik.FramesPerSecond()) << "\n";
  }
  s << "(marker errors over the markers fitted: rejected gap-edge samples, listed in <trial>_markers.csv, left out;\n"
       " excl: the markers excluded from the fit (seen, not fitted), their errors apart; static: the --static\n"
       " trial's fit; samples: the trial's rows of the training set, at the training rate" +
           std::string(prior_written ? "" : ", none without a prior") + ")\n";
  bool any_flagged = false;
  for (const ConvertTrialSummary& t : trials) {
    const std::string why = t.flag_reasons.BriefReport();
    if (why.empty()) continue;
    if (!any_flagged) s << "why flagged (flagged frames stay out of the .mot and the training set; all reasons in convert.yaml):\n";
    any_flagged = true;
    s << "  " << why << "\n";
  }
  if (prior_written) {
    s << "training samples: " << num_training_samples;
    if (sigma > 0) s << ", sigma " << std::setprecision(6) << sigma << " rad";
  } else {
    s << "no training set or prior written (--no-prior)";
  }
  for (const ConvertTrialSummary& t : trials) {
    if (t.reference.empty()) continue;
    const bool guessed = t.reference_model.rfind("auto", 0) == 0;
    s << "\n" << t.trial << " vs " << t.reference << " (knee sign " << (guessed ? "" : "of ") << t.reference_model
      << "), deg:\n"
      << JointComparisonTable(t.reference_comparison);
  }
  return s.str();
}

LumbarChoice ChooseAddBioLumbar(const OsimReadSummary& summary, const std::vector<ConvertTrialInput>& trials) {
  LumbarChoice choice;
  const std::string lumbar_coordinates =
      Join(std::vector<std::string>(std::begin(kLumbarCoordinateNames), std::end(kLumbarCoordinateNames)));
  if (!HasFreeableLumbar(summary)) {
    choice.reason = "--addbio-ik default, but " + summary.file + " has no lumbar joint to free (a body 'torso' with " +
                    lumbar_coordinates + ")";
    return choice;
  }
  const std::vector<std::string> torso = TorsoMarkers(summary);
  for (const ConvertTrialInput& t : trials) {
    const MarkerRecording& rec = t.recording;
    std::vector<std::string> recorded;
    for (const std::string& name : torso) {
      const int column = rec.MarkerIndex(name);
      if (column >= 0 && rec.NumValidFrames(column) > 0) recorded.push_back(name);
    }
    if (static_cast<int>(recorded.size()) < kMinTorsoMarkers) {
      choice.reason = "--addbio-ik default, but " + t.files.trial.filename().string() + " records " +
                      (recorded.empty() ? std::string("none") : Join(recorded)) + " of the model's torso markers (" +
                      (torso.empty() ? std::string("none") : Join(torso)) + "; " + std::to_string(kMinTorsoMarkers) +
                      " needed to fit the trunk)";
      return choice;
    }
  }
  choice.free = true;
  choice.reason = "--addbio-ik default (AddBiomechanics fits the whole body): the model has " + lumbar_coordinates +
                  " and every trial records at least " + std::to_string(kMinTorsoMarkers) + " of its torso markers (" + Join(torso) +
                  "); --lock-lumbar keeps it locked";
  return choice;
}

std::string JointComparisonCsv(const std::vector<JointComparison>& rows) {
  std::ostringstream s;
  s << "joint,num_rows,rmse,rmse_offset_removed,offset,max_abs_difference\n";
  for (const JointComparison& c : rows) {
    s << c.joint << ',' << c.num_samples << ',' << FormatDouble(c.rmse) << ',' << FormatDouble(c.rmse_offset_removed)
      << ',' << FormatDouble(c.offset) << ',' << FormatDouble(c.max_abs_difference) << '\n';
  }
  return s.str();
}

std::string JointComparisonTable(const std::vector<JointComparison>& rows, const std::string& indent) {
  constexpr double kDeg = 180.0 / M_PI;
  std::ostringstream s;
  s << indent << std::left << std::setw(20) << "joint" << std::right << std::setw(7) << "rows" << std::setw(9) << "rmse"
    << std::setw(13) << "rmse-offset" << std::setw(9) << "offset" << std::setw(9) << "max |d|";
  s << std::fixed << std::setprecision(2);
  for (const JointComparison& c : rows) {
    s << "\n" << indent << std::left << std::setw(20) << c.joint << std::right << std::setw(7) << c.num_samples;
    if (c.num_samples == 0) {
      s << std::setw(9) << "-" << std::setw(13) << "-" << std::setw(9) << "-" << std::setw(9) << "-";
      continue;
    }
    s << std::setw(9) << c.rmse * kDeg << std::setw(13) << c.rmse_offset_removed * kDeg << std::setw(9)
      << c.offset * kDeg << std::setw(9) << c.max_abs_difference * kDeg;
  }
  return s.str();
}

namespace {

// RunConvert's checks of the options and the trials' names, before anything is read.
void CheckConvertRun(const std::vector<ConvertTrial>& trials, const ConvertOptions& options) {
  options.Validate();
  CheckOutputFolder(options.out_dir, "--out");  // a file there, or a read-only place: before any work
  if (trials.empty()) ThrowInputError("convert", "no trial given", "Name one or more TRC/C3D trials");
  std::set<std::string> stems;
  for (const ConvertTrial& t : trials) {
    if (!stems.insert(Stem(t.trial)).second) {
      ThrowInputError(t.trial.string(), "two trials share the file stem '" + Stem(t.trial) + "' (outputs are named after it)",
                      "Convert them into different --out folders");
    }
  }
}

// The checks of the trials read against the options, before any IK: the low-pass cut-off against
// each trial's rate, and the recorded lumbar choice against the kinematics' extra coordinates.
void CheckTrialsRead(const std::vector<ConvertTrialInput>& inputs, const ConvertOptions& options,
                     const MarkerKinematics* kinematics) {
  for (const ConvertTrialInput& t : inputs) {
    const double rate = t.recording.frame_rate();
    if (options.ik.filter.cutoff_hz > 0.0 && !(options.ik.filter.cutoff_hz < 0.5 * rate)) {
      ThrowInputError(t.files.trial.string(),
                      "the marker low-pass cut-off (--cutoff) " + FormatDouble(options.ik.filter.cutoff_hz) +
                          " Hz is not below half this trial's frame rate of " + FormatDouble(rate) + " Hz (" +
                          FormatDouble(0.5 * rate) + " Hz)",
                      "Give --cutoff well below " + FormatDouble(0.5 * rate) +
                          " Hz (6-15 Hz for walking and running) or 0 to turn filtering off");
    }
  }
  if (options.lumbar) {
    const std::vector<std::string> extra = kinematics ? kinematics->extra_coordinate_names() : std::vector<std::string>{};
    const bool lumbar_free = std::find(extra.begin(), extra.end(), kLumbarCoordinateNames[0]) != extra.end();
    LEGTRACK_CHECK(lumbar_free == options.lumbar->free)
        << "ConvertOptions::lumbar says " << options.lumbar->BriefReport() << ", the IK kinematics' extra coordinates are ["
        << Join(extra) << "]";
  }
}

ConvertTrialSummary TrialSummaryOf(const ConvertedTrial& c) {
  ConvertTrialSummary ts;
  ts.trial = c.input.trial.filename().string();
  ts.static_trial = c.input.static_trial.empty() ? "" : c.input.static_trial.filename().string();
  ts.marker_set = c.marker_set.name;
  if (c.scaling) ts.scaling = c.scaling->summary;
  ts.ik = c.ik.summary;
  ts.flag_reasons = SummarizeFlagReasons(c.ik);
  ts.flag_reasons.trial = ts.trial;
  if (c.reference) {
    ts.reference = c.input.reference.filename().string();
    ts.reference_model = c.reference_model;
    ts.reference_comparison = c.reference_comparison;
  }
  return ts;
}

// Frames per second of the trial's IK frames (`fallback` with fewer than 2).
double TrialRate(const IkTrialResult& ik, double fallback) {
  return ik.summary.num_frames > 1 ? (ik.times.size() - 1) / (ik.times.back() - ik.times.front()) : fallback;
}

// The training set's columns as it is built: the joints (indices into kJointNames) and the samples.
struct TrainingColumns {
  std::vector<int> joints;
  std::vector<Eigen::VectorXd> samples;
};

// Adds the trial's runs of consecutive unflagged frames to the set, each resampled on its own (no
// interpolation across gaps), one recording per run; returns the samples added.
int AddTrainingRuns(const ConvertedTrial& c, const std::string& sha256, TrainingColumns* columns, TrainingSet* set) {
  int added = 0, run = 0;
  for (size_t f = 0; f < c.ik.frames.size();) {
    if (c.ik.frames[f].flagged) {
      ++f;
      continue;
    }
    std::vector<double> times;
    std::vector<std::array<double, 12>> values;
    for (; f < c.ik.frames.size() && !c.ik.frames[f].flagged; ++f) {
      times.push_back(c.ik.times[f]);
      std::array<double, 12> a;
      for (int j = 0; j < kNumJoints; ++j) a[j] = c.ik.frames[f].pose.angles[j];
      values.push_back(a);
    }
    if (times.size() < 2) continue;
    const auto resampled = ResampleLinear(times, values, set->sample_rate);
    RecordingInfo info;
    info.path = c.input.trial.string() + (run > 0 ? "#run=" + std::to_string(run) : "");
    info.sha256 = sha256;
    info.format = c.input.trial.extension().string().substr(1);
    info.source_model = "legtrack";
    info.source_rate = TrialRate(c.ik, 0.0);
    info.num_source_rows = static_cast<int>(times.size());
    info.num_samples = static_cast<int>(resampled.size());
    set->recordings.push_back(info);
    for (const auto& r : resampled) {
      Eigen::VectorXd v(columns->joints.size());
      for (size_t k = 0; k < columns->joints.size(); ++k) v[k] = r[columns->joints[k]];
      columns->samples.push_back(v);
      set->trial.push_back(static_cast<int>(set->recordings.size()) - 1);
    }
    added += static_cast<int>(resampled.size());
    ++run;
  }
  return added;
}

// The training set of every trial's unflagged frames at the training rate; `summary` receives each
// trial's summary and the sample counts.
TrainingSet BuildConvertTrainingSet(const std::vector<ConvertedTrial>& converted,
                                    const std::vector<ConvertTrialInput>& inputs, const ConvertOptions& options,
                                    ConvertSummary* summary) {
  TrainingSet set;
  set.sample_rate = options.training.sample_rate;
  TrainingColumns columns;
  if (options.training.joints.empty()) {
    for (int j = 0; j < kNumJoints; ++j) columns.joints.push_back(j);
  } else {
    for (const std::string& name : options.training.joints) columns.joints.push_back(JointIndexFromName(name));
  }
  for (int j : columns.joints) set.joint_names.emplace_back(kJointNames[j]);
  for (size_t i = 0; i < converted.size(); ++i) {
    ConvertTrialSummary ts = TrialSummaryOf(converted[i]);
    ts.num_training_samples = AddTrainingRuns(converted[i], inputs[i].sha256, &columns, &set);
    summary->trials.push_back(ts);
  }
  set.samples.resize(static_cast<Eigen::Index>(columns.joints.size()), static_cast<Eigen::Index>(columns.samples.size()));
  for (size_t i = 0; i < columns.samples.size(); ++i) set.samples.col(static_cast<Eigen::Index>(i)) = columns.samples[i];
  summary->num_training_samples = set.num_samples();
  summary->prior_written = options.write_prior;
  return set;
}

// The per-trial pictures (chart and file), checked before anything is written; none without
// ConvertOptions::draw_charts.
std::vector<ChartPicture> TrialPictures(const std::vector<ConvertedTrial>& converted, const ConvertOptions& options) {
  std::vector<ChartPicture> pictures;
  if (!options.draw_charts) return pictures;
  for (const ConvertedTrial& c : converted) {
    const std::string stem = Stem(c.input.trial);
    pictures.push_back({TrialAnglesChart(c), options.out_dir / (stem + "_angles.png")});
    pictures.push_back({TrialMarkerErrorChart(c), options.out_dir / (stem + "_marker_errors.png")});
  }
  for (const ChartPicture& p : pictures) ValidateLineChart(p.chart);
  return pictures;
}

// <stem>_markers.csv: per frame the numeric columns, then `rejected`: the IK markers whose sample was
// rejected as a gap-edge outlier in that frame, separated by ';' (empty when none).
void WriteMarkersCsv(const IkTrialResult& ik, const std::filesystem::path& path) {
  AtomicFileWriter csv(path);
  csv.stream() << "frame,time,flagged,num_markers,rms_error,max_error,excluded_rms_error,excluded_max_error";
  for (size_t i = 0; i < ik.marker_names.size(); ++i) {
    const bool excluded = i < ik.marker_excluded.size() && ik.marker_excluded[i];
    csv.stream() << ',' << ik.marker_names[i] << (excluded ? "_excluded_error" : "_error");
  }
  csv.stream() << ",rejected\n";
  for (size_t f = 0; f < ik.frames.size(); ++f) {
    const IkFrameResult& r = ik.frames[f];
    std::vector<double> row = {static_cast<double>(f), ik.times[f], r.flagged ? 1.0 : 0.0,
                               static_cast<double>(r.num_markers), r.flagged ? kNaN : r.rms_error,
                               r.flagged ? kNaN : r.max_error, r.flagged ? kNaN : r.excluded_rms_error,
                               r.flagged ? kNaN : r.excluded_max_error};
    for (size_t i = 0; i < ik.marker_names.size(); ++i) row.push_back(i < r.marker_errors.size() ? r.marker_errors[i] : kNaN);
    for (size_t i = 0; i < row.size(); ++i) csv.stream() << (i ? "," : "") << FormatDouble(row[i]);
    csv.stream() << ',';
    for (size_t i = 0; i < r.rejected_markers.size(); ++i) {
      csv.stream() << (i ? ";" : "") << ik.marker_names[r.rejected_markers[i]];
    }
    csv.stream() << '\n';
  }
  csv.Commit();
}

// <stem>.mot: the unflagged frames' angles and extra coordinates (none written when every frame is flagged).
void WriteTrialMotion(const IkTrialResult& ik, const std::filesystem::path& path, const std::string& stem) {
  Motion motion;
  std::vector<std::vector<double>> extra;  // the extra coordinates of the unflagged frames
  motion.sample_rate = TrialRate(ik, 60.0);
  for (size_t f = 0; f < ik.frames.size(); ++f) {
    if (ik.frames[f].flagged) continue;
    motion.times.push_back(ik.times[f]);
    motion.poses.push_back(ik.frames[f].pose);
    extra.push_back(ik.frames[f].extra_coordinates);
  }
  if (!motion.poses.empty()) WriteMotionMot(path, motion, stem, ik.extra_coordinate_names, extra);
}

// A trial's files: markers CSV, .mot, comparison with its reference, and its subject model (one per
// static trial, except when the hip centres or knee axes come from each trial; `models_written`
// holds the model stems written).
void WriteTrialFiles(const ConvertedTrial& c, const ConvertOptions& options, std::set<std::string>* models_written) {
  const std::string stem = Stem(c.input.trial);
  WriteMarkersCsv(c.ik, options.out_dir / (stem + "_markers.csv"));
  WriteTrialMotion(c.ik, options.out_dir / (stem + ".mot"), stem);
  if (c.reference) {
    WriteFileAtomically(options.out_dir / (stem + "_vs_reference.csv"), JointComparisonCsv(c.reference_comparison));
  }
  if (!c.scaling) return;
  const bool per_trial = c.input.static_trial.empty() || options.scaling.hip_centre == HipCentreMethod::kFunctional ||
                         options.scaling.knee_axis_from_motion;
  const std::string model_stem = per_trial ? stem : Stem(c.input.static_trial);
  if (models_written->insert(model_stem).second) {
    WriteLegModel(options.out_dir / (model_stem + "_model.yaml"), c.scaling->model);
  }
}

// A trial's `flagged` counts (convert.yaml).
void EmitFlaggedCounts(const FlagReasonSummary& why, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::Key << "flagged" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "frames" << YAML::Value << why.num_flagged;
  y << YAML::Key << "no_marker_seen" << YAML::Value << why.num_no_markers;
  y << YAML::Key << "partly_in_view" << YAML::Value << why.num_partly_in_view;
  y << YAML::Key << "other" << YAML::Value << why.num_other;
  y << YAML::Key << "out_of_view" << YAML::Value << YAML::BeginMap;
  EmitFrameRuns(why.out_of_view, &y);
  y << YAML::EndMap;
  y << YAML::EndMap;
}

// A trial's `flag_reasons` list (convert.yaml).
void EmitFlagReasons(const FlagReasonSummary& why, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::Key << "flag_reasons" << YAML::Value << YAML::BeginSeq;
  for (const FlagReasonGroup& g : why.groups) {
    y << YAML::BeginMap;
    y << YAML::Key << "reason" << YAML::Value << g.Reason();
    y << YAML::Key << "kind" << YAML::Value << IkFlagCauseKindToString(g.cause.kind);
    if (!g.cause.segment.empty()) {
      y << YAML::Key << "segment" << YAML::Value << g.cause.segment;
      y << YAML::Key << "markers_seen" << YAML::Value << g.cause.num_seen;
      y << YAML::Key << "markers_needed" << YAML::Value << g.cause.num_needed;
    }
    if (!g.cause.solver_message.empty()) y << YAML::Key << "solver_message" << YAML::Value << g.cause.solver_message;
    y << YAML::Key << "frames" << YAML::Value << g.num_frames;
    y << YAML::Key << "missing" << YAML::Value << YAML::BeginSeq;
    for (const FlagReasonGroup::Marker& m : g.missing) {
      y << YAML::Flow << YAML::BeginMap << YAML::Key << "marker" << YAML::Value << m.name << YAML::Key << "frames"
        << YAML::Value << m.frames << YAML::Key << "gap_frames" << YAML::Value << m.gap_frames << YAML::EndMap;
    }
    y << YAML::EndSeq;
    EmitFrameRuns(g.runs, &y);
    y << YAML::Key << "remedy" << YAML::Value << g.Remedy();
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;
}

// A trial's `reference` map (convert.yaml): the file, its hash, its knee sign and the comparison.
void EmitReferenceRecord(const ConvertedTrial& c, const std::string& sha256, YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::Key << "reference" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "file" << YAML::Value << c.input.reference.string();
  y << YAML::Key << "sha256" << YAML::Value << sha256;
  y << YAML::Key << "knee_sign_of" << YAML::Value << c.reference_model;
  y << YAML::Key << "comparison" << YAML::Value << YAML::BeginSeq;
  for (const JointComparison& j : c.reference_comparison) {
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "joint" << YAML::Value << j.joint << YAML::Key << "num_rows"
      << YAML::Value << j.num_samples << YAML::Key << "rmse" << YAML::Value << YamlNumber(j.rmse) << YAML::Key
      << "rmse_offset_removed" << YAML::Value << YamlNumber(j.rmse_offset_removed) << YAML::Key << "offset"
      << YAML::Value << YamlNumber(j.offset) << YAML::Key << "max_abs_difference" << YAML::Value
      << YamlNumber(j.max_abs_difference) << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
}

// One entry of convert.yaml's `trials`: the files and their hashes, the set, the summaries, why
// frames were flagged, the training samples and the reference.
void EmitTrialRecord(const ConvertedTrial& c, const ConvertTrialSummary& t, const ConvertTrialInput& input,
                     YAML::Emitter* out) {
  YAML::Emitter& y = *out;
  y << YAML::BeginMap;
  y << YAML::Key << "trial" << YAML::Value << c.input.trial.string();
  y << YAML::Key << "sha256" << YAML::Value << input.sha256;
  y << YAML::Key << "static_trial" << YAML::Value << c.input.static_trial.string();
  y << YAML::Key << "static_sha256" << YAML::Value << input.static_sha256;
  y << YAML::Key << "marker_set" << YAML::Value << c.marker_set.name;
  y << YAML::Key << "marker_set_source" << YAML::Value << c.marker_set.source.string();
  y << YAML::Key << "ik" << YAML::Value << t.ik.BriefReport();
  if (t.scaling) y << YAML::Key << "scaling" << YAML::Value << t.scaling->BriefReport();
  EmitFlaggedCounts(t.flag_reasons, &y);
  EmitFlagReasons(t.flag_reasons, &y);
  y << YAML::Key << "training_samples" << YAML::Value << t.num_training_samples;
  if (c.reference) EmitReferenceRecord(c, input.reference_sha256, &y);
  y << YAML::EndMap;
}

// What a run computed, for writing its outputs.
struct ConvertResults {
  const std::vector<ConvertTrialInput>& inputs;
  const std::vector<ConvertedTrial>& converted;
  const TrainingSet& set;
  const ConvertSummary& summary;
  const OsimIkSetup* setup;
  const LegModel* model;
  const MarkerKinematics* kinematics;
};

// convert.yaml: the program, the resolved configuration and the summaries.
void WriteRunRecord(const ConvertResults& r, const ConvertOptions& options) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "program" << YAML::Value << VersionString();
  y << YAML::Key << "options" << YAML::Value;
  EmitConvertOptions(options, r.setup, r.model, r.kinematics, &y);
  y << YAML::Key << "trials" << YAML::Value << YAML::BeginSeq;
  for (size_t i = 0; i < r.converted.size(); ++i) EmitTrialRecord(r.converted[i], r.summary.trials[i], r.inputs[i], &y);
  y << YAML::EndSeq;
  y << YAML::Key << "training_samples" << YAML::Value << r.summary.num_training_samples;
  y << YAML::Key << "sigma" << YAML::Value << YamlNumber(r.summary.sigma);
  y << YAML::EndMap;
  WriteYamlAtomically(options.out_dir / "convert.yaml", y);
}

// Writes every output through one transaction, renamed into place together at its Commit() (none on
// a failure, e.g. a full disk or a folder where a file goes); a folder made here is removed again
// then when it is left empty.
void WriteConvertOutputs(const ConvertResults& r, const ConvertOptions& options,
                         const std::vector<ChartPicture>& pictures) {
  std::error_code ec;
  const bool out_existed = std::filesystem::exists(options.out_dir, ec);
  struct RemoveIfMadeAndEmpty {
    const std::filesystem::path& dir;
    bool made;
    bool done = false;
    ~RemoveIfMadeAndEmpty() {
      std::error_code e;
      if (made && !done && std::filesystem::is_empty(dir, e)) std::filesystem::remove(dir, e);
    }
  } made_folder{options.out_dir, !out_existed};
  std::filesystem::create_directories(options.out_dir);
  OutputTransaction transaction;  // destroyed before made_folder: the temporaries go first
  if (!pictures.empty()) options.draw_charts(pictures);
  std::set<std::string> models_written;
  for (const ConvertedTrial& c : r.converted) WriteTrialFiles(c, options, &models_written);
  if (options.write_prior) {
    WriteTrainingSetCsv(options.out_dir / "training.csv", r.set);
    WritePrior(options.out_dir / "prior.yaml", r.set, r.summary.sigma, options.sigma_rule, options.training);
  }
  WriteRunRecord(r, options);
  transaction.Commit();
  made_folder.done = true;
}

}  // namespace

ConvertSummary RunConvert(const std::vector<ConvertTrial>& trials, const ConvertOptions& options, const LegModel* model,
                          const MarkerKinematics* kinematics) {
  CheckConvertRun(trials, options);  // before reading
  return RunConvert(ReadConvertTrials(trials, options.read), options, model, kinematics);
}

ConvertSummary RunConvert(const std::vector<ConvertTrialInput>& inputs, const ConvertOptions& options,
                          const LegModel* model, const MarkerKinematics* kinematics) {
  std::vector<ConvertTrial> trials;
  for (const ConvertTrialInput& in : inputs) trials.push_back(in.files);
  CheckConvertRun(trials, options);
  CheckTrialsRead(inputs, options, kinematics);
  // Everything is computed before anything is written. The IK setup and the marker set are read once.
  SharedTrialInputs shared = ReadSharedTrialInputs(options);
  std::vector<ConvertedTrial> converted;
  for (const ConvertTrialInput& t : inputs) {
    LogInfo("converting " + t.files.trial.string());
    converted.push_back(ConvertTrialWithShared(t, options, &shared, model, kinematics));
  }
  ConvertSummary summary;
  const TrainingSet set = BuildConvertTrainingSet(converted, inputs, options, &summary);
  if (options.write_prior) {
    CheckTrainingSamples(set.samples, "training set of " + CountOf(trials.size(), "trial"));
    const KernelWidthReport report = ComputeKernelWidthReport(set.samples, set.trial, options.kernel_width);
    summary.sigma = report.SigmaOf(options.sigma_rule);
    if (!report.isolated_sample_warning.empty()) LogWarning(report.isolated_sample_warning);
  }
  const std::vector<ChartPicture> pictures = TrialPictures(converted, options);
  const ConvertResults results{inputs, converted, set, summary, shared.setup ? &*shared.setup : nullptr, model, kinematics};
  WriteConvertOutputs(results, options, pictures);
  return summary;
}

namespace {

// Linear interpolation of our angle j at time t over unflagged neighbours; NaN outside or across a
// flagged frame.
double AngleAt(const IkTrialResult& ours, int joint, double t) {
  const auto& times = ours.times;
  if (times.empty() || t < times.front() - 1e-9 || t > times.back() + 1e-9) return kNaN;
  size_t hi = std::lower_bound(times.begin(), times.end(), t - 1e-9) - times.begin();
  if (hi >= times.size()) hi = times.size() - 1;
  if (std::abs(times[hi] - t) < 1e-9) return ours.frames[hi].flagged ? kNaN : ours.frames[hi].pose.angles[joint];
  if (hi == 0) return kNaN;
  const size_t lo = hi - 1;
  if (ours.frames[lo].flagged || ours.frames[hi].flagged) return kNaN;
  const double a = (t - times[lo]) / (times[hi] - times[lo]);
  return (1 - a) * ours.frames[lo].pose.angles[joint] + a * ours.frames[hi].pose.angles[joint];
}

JointComparison Compare(const std::string& name, const std::vector<double>& ours, const std::vector<double>& ref) {
  JointComparison c;
  c.joint = name;
  double sum = 0, sum_sq = 0;
  int n = 0;
  for (size_t i = 0; i < ours.size(); ++i) {
    if (!std::isfinite(ours[i]) || !std::isfinite(ref[i])) continue;
    const double d = ours[i] - ref[i];
    c.max_abs_difference = std::max(c.max_abs_difference, std::abs(d));
    sum += d;
    sum_sq += d * d;
    ++n;
  }
  c.num_samples = n;
  if (n == 0) return c;
  c.offset = sum / n;
  c.rmse = std::sqrt(sum_sq / n);
  c.rmse_offset_removed = std::sqrt(std::max(0.0, sum_sq / n - c.offset * c.offset));
  return c;
}

}  // namespace

std::vector<JointComparison> CompareWithStorage(const IkTrialResult& ours, const OpenSimStorage& reference,
                                                bool knee_flexion_negative, double start_time, double end_time) {
  const int time_column = reference.ColumnIndex("time");
  LEGTRACK_CHECK(time_column >= 0) << reference.source.string() << " has no time column";
  const double to_radians = reference.in_degrees ? M_PI / 180.0 : 1.0;
  std::vector<JointComparison> out;
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string name(kJointNames[j]);
    const int column = reference.ColumnIndex(name);
    if (column < 0) continue;
    const double sign = (knee_flexion_negative && (j == kKneeAngleR || j == kKneeAngleL)) ? -1.0 : 1.0;
    std::vector<double> a, b;
    for (const auto& row : reference.rows) {
      const double t = row[time_column];
      if (t < start_time - 1e-9 || t > end_time + 1e-9) continue;
      a.push_back(AngleAt(ours, j, t));
      b.push_back(sign * to_radians * row[column]);
    }
    out.push_back(Compare(name, a, b));
  }
  return out;
}

std::vector<JointComparison> CompareWithPlugInGait(const IkTrialResult& ours, const MarkerRecording& recording) {
  struct Item {
    const char* point;
    int joint;
  };
  const Item items[] = {{"RHipAngles", kHipFlexionR},  {"RKneeAngles", kKneeAngleR}, {"RAnkleAngles", kAnkleAngleR},
                        {"LHipAngles", kHipFlexionL},  {"LKneeAngles", kKneeAngleL}, {"LAnkleAngles", kAnkleAngleL}};
  std::vector<JointComparison> out;
  for (const Item& item : items) {
    const NonMarkerPoint* point = recording.FindNonMarkerPoint(item.point);
    if (point == nullptr) point = recording.FindNonMarkerPoint(std::string(item.point) + "V");
    if (point == nullptr) continue;
    std::vector<double> a, b;
    for (int f = 0; f < recording.NumFrames() && f < static_cast<int>(ours.frames.size()); ++f) {
      a.push_back(ours.frames[f].flagged ? kNaN : ours.frames[f].pose.angles[item.joint]);
      b.push_back(point->IsValid(f) ? point->values[f].x() * M_PI / 180.0 : kNaN);
    }
    out.push_back(Compare(std::string(kJointNames[item.joint]) + " (" + point->name + " X)", a, b));
  }
  return out;
}

}  // namespace legtrack
