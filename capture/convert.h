// The library side of `legtrack-convert`: marker recordings -> marker set -> subject scaling (static
// trial) -> inverse kinematics -> joint angles, the training set and the Parzen prior. The command's
// run as one call (its files, model and choices over ConvertOptions): capture/convert_command.h.
//
// RunConvert writes, only after every input has been read and solved (bad input: InputError, nothing written;
// a trial none of whose frames could be solved, or whose markers are far too small or large for a
// person in its file's stated unit, is bad input), all through one OutputTransaction
// (core/output_transaction.h: a failure midway, e.g. a full disk, changes no file; the output folder
// is checked with CheckOutputFolder before anything is read):
//   DIR/<trial stem>.mot          OpenSim motion of the unflagged frames (degrees, OUR names and signs:
//                                 knee flexion positive; the pelvis in OpenSim's Y-up ground)
//   DIR/<trial stem>_markers.csv  per frame: frame, time, flagged, num_markers, rms_error, max_error
//                                 (m; the fit's quality: over the markers fitted), excluded_rms_error,
//                                 excluded_max_error (m; over the markers excluded from the fit,
//                                 InverseKinematicsOptions::excluded_markers, nan when none), one
//                                 column per IK marker: <marker>_error, or <marker>_excluded_error for
//                                 an excluded one (m, nan = missing or rejected), then `rejected`: the
//                                 markers whose sample was rejected as a gap-edge outlier
//                                 (capture/marker_outliers.h), ';'-separated; num_markers and the
//                                 errors are over the markers used (valid, not rejected)
//   DIR/<static stem>_model.yaml  the subject model (+ .ply mesh), model/model_io.h format (named
//                                 after the trial when scaled from it or with functional hip centres)
//   DIR/training.csv              the training set (prior/training_set.h CSV: a "# legtrack training
//                                 set" comment line, joints in radians + trial), every trial's
//                                 unflagged frames resampled to the prior's rate; static trials never
//                                 enter it
//   DIR/prior.yaml                the prior (prior/prior_file.h) with its sigma (FLANN rule by default)
//                                 and samples in DIR/prior.samples.csv
//   DIR/<trial stem>_angles.png   (with ConvertOptions::draw_charts) the 12 angles in degrees against
//                                 time, a panel per joint kind, right and left in two colours, the
//                                 reference dashed, flagged frames shaded (capture/convert_charts.h)
//   DIR/<trial stem>_marker_errors.png  per-frame RMS and max marker error (mm) of the fitted markers
//                                 with OpenSim's IK guidelines (RMS 2 cm, max 4 cm) dashed, flagged
//                                 frames shaded; with excluded markers their RMS and max in a second
//                                 panel
//   DIR/<picture stem>.chart.yaml beside each picture, the chart it draws (render/chart.h spec: the
//                                 data behind the picture; legtrack-plot redraws it)
//   DIR/<trial stem>_vs_reference.csv  (with a reference) per joint: joint, num_rows, rmse,
//                                 rmse_offset_removed, offset, max_abs_difference (radians; see
//                                 JointComparison)
//   DIR/convert.yaml              the resolved configuration (every option that changes the results,
//                                 the static trial's IK options included; the model, the IK
//                                 kinematics and, for an .osim chain, its file, SHA-256, function
//                                 reading and extra coordinates; `lumbar`: whether the lumbar joint
//                                 was free and why, ConvertOptions::lumbar), the program version and
//                                 the summaries; per trial the SHA-256 of the trial (`sha256`), its
//                                 static trial (`static_sha256`, "" without one) and its reference,
//                                 each of the bytes parsed (every input file is read once), and
//                                 `flag_reasons`: why its frames were
//                                 flagged (capture/flag_reasons.h), a list of groups, most frames
//                                 first: reason, kind, segment, markers_seen, markers_needed,
//                                 frames, missing (per marker: frames, gap_frames), frame_ranges, time_ranges
//                                 ([first, last], frames and s), remedy
// With scaling.hip_centre = functional the hip centres come from SCoRE over the trial itself
// (capture/functional_joint.h), placed into the static trial by the pelvis markers.
// Trials sharing a static trial share its subject model. Without a static trial a trial is scaled
// from its own first frame that shows every landmark (a fallback: the zero of the angles then depends
// on that frame's pose, and the foot is assumed flat in it).
//
// A LegModel with markers from elsewhere (e.g. an OpenSim model reader) can replace the scaling:
// pass it as `model` (its marker names must be the set's entry names), and optionally `kinematics`,
// the marker kinematics IK solves over (capture/marker_kinematics.h; e.g. the exact OpenSim chain of
// the same .osim, capture/osim_model.h ReadOsimLegModelAndChain). Without it IK uses the model's own
// twist chain.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "capture/flag_reasons.h"
#include "capture/inverse_kinematics.h"
#include "capture/marker_set.h"
#include "capture/recording_io.h"
#include "capture/scaling.h"
#include "core/opensim_storage.h"
#include "model/leg_model.h"
#include "prior/kernel_width.h"
#include "prior/training_set.h"
#include "render/chart.h"

namespace legtrack {

struct OsimReadSummary;  // capture/osim_model.h

struct ConvertTrial {
  ConvertTrial() = default;
  ConvertTrial(std::filesystem::path trial_file, std::filesystem::path static_file = {},
               std::filesystem::path reference_file = {})
      : trial(std::move(trial_file)), static_trial(std::move(static_file)), reference(std::move(reference_file)) {}

  std::filesystem::path trial;
  // Static calibration trial for scaling; empty = scale from the trial itself (see above).
  std::filesystem::path static_trial;
  // Reference angles of the same trial to compare with and draw (an OpenSim .mot/.sto: degrees or
  // radians as its inDegrees says, OpenSim coordinate names, the knee sign of
  // ConvertOptions::reference_model; rows matched by time); empty (default) = none.
  std::filesystem::path reference;
};

// Whether IK frees the lumbar joint of an .osim model (its coordinates extra coordinates of the exact
// chain, capture/osim_model.h WithFreeLumbar, the torso's markers fitted through them) and why: what
// the caller chose (capture/convert_command.h: AddBiomechanics' IK's default, ChooseAddBioLumbar, or
// the lumbar joint asked free or locked).
struct LumbarChoice {
  bool free = false;
  std::string reason;  // one line: the flag, or what the model and the trials have
  // "lumbar joint free: <reason>" or "lumbar joint locked: <reason>", for the terminal.
  std::string BriefReport() const;
};

struct ConvertOptions {
  // Output folder (created). Required.
  std::filesystem::path out_dir;
  // A shipped set's name or a YAML file; empty (default) = found from each recording's marker names
  // among the shipped sets (SelectMarkerSet).
  std::string marker_set;
  // An OpenSim InverseKinematicsTool setup (.xml) whose IKMarkerTask weights replace the marker
  // set's (capture/osim_model.h WithOsimIkWeights), to compare like with like with the IK that setup
  // ran; empty (default) = the set's own weights.
  std::filesystem::path ik_setup;
  // Model markers (by name) added to the marker set, on the segment the given model carries them,
  // optional, before the setup's weights apply: e.g. an .osim's trunk markers with a free lumbar
  // joint (OsimReadSummary::markers_on_extra_bodies, with the lumbar joint free). Needs a given
  // model; a name the model lacks is an InputError. Default: none.
  std::vector<std::string> added_set_markers;
  // The lumbar joint of the given .osim chain as its caller chose it, for the run record
  // (convert.yaml `lumbar`: free, reason); the chain passed to RunConvert is what frees it, and
  // RunConvert checks the two agree (free exactly when the kinematics' extra coordinates include
  // lumbar_extension). Empty (default): not recorded (no choice made, e.g. no .osim).
  std::optional<LumbarChoice> lumbar;
  ScalingOptions scaling;
  InverseKinematicsOptions ik;
  // Leave the marker set's tracking markers (MarkerSetEntry::tracking: the thigh and shank clusters)
  // out of the fit, added to ik.excluded_markers for each trial's set: AddBiomechanics' IK on our own
  // scaling (ConvertRequest::addbio_ik without a model, which also turns ik.joint_targets on). A
  // set that marks no tracking marker is an InputError naming it. Default false. On the
  // AddBiomechanics walking trials, with the joint terms and the functional knee axis, it brings tier
  // (b) against AddBiomechanics' IK within 3 deg on every joint but one right ankle (3.05 deg;
  // README, tests/capture/convert_test.cc AddBiomechanicsWalkingAgainstItsIk).
  bool exclude_tracking_markers = false;
  // Rate (default 60 Hz, the paper's camera rate) and joints of the training set; see
  // prior/training_set.h. `source_model` and `csv_rate` are unused here.
  TrainingSetOptions training;
  // Kernel-width rule of the prior (default: the paper's maximum nearest-neighbour distance).
  SigmaRule sigma_rule = SigmaRule::kMaxNearestNeighbor;
  KernelWidthOptions kernel_width;
  // Readers' options (up axis and units from the files by default).
  RecordingReadOptions read;
  // Write training.csv and prior.yaml (default true; off when only angles are wanted).
  bool write_prior = true;
  // Knee sign of the references: an entry of prior/training_set.h SourceModelTable() (gait2354,
  // rajagopal, legtrack, ...) or "auto" (default): legtrack's own .mot by its header, otherwise
  // negative in flexion when the file's median knee angle is below -5 degrees (ResolveSourceModel).
  std::string reference_model = "auto";
  // Draws charts into their PNG files and keeps each chart's spec beside (inside the run's
  // OutputTransaction), for the per-trial pictures; returns whether they were drawn. Empty (default)
  // = no pictures. legtrack-convert passes render/chart_plot.h PlotLineCharts (legtrack-plot).
  std::function<bool(const std::vector<ChartPicture>&)> draw_charts;
  // Throws InputError "convert.<field> = <value>: <rule>" for the first invalid field (out_dir empty,
  // sigma_rule fixed, an unknown reference_model, an empty added_set_markers name), or its section's
  // (scaling, ik, training, kernel_width: their own Validate). Called by RunConvert before anything is
  // read.
  void Validate() const;
};

// ConvertOptions as declared fields (core/option_fields.h), in the order and with the keys of the
// `options` map of convert.yaml: marker_set ("auto" for empty), ik_setup, read, scaling, ik,
// exclude_tracking_markers, training_sample_rate, training_joints, training_locked_range, sigma_rule,
// kernel_width, write_prior, reference_model, added_set_markers. Not among them: out_dir, lumbar
// and draw_charts (what a run is given, not how it converts).
class OptionVisitor;
void VisitFields(ConvertOptions& options, OptionVisitor& visit);

// Per-joint agreement of our angles with a reference, over the reference's rows inside
// [start_time, end_time] that fall within unflagged frames of ours (ours interpolated linearly).
struct JointComparison {
  std::string joint;
  int num_samples = 0;
  double rmse = 0.0;          // radians, raw
  double offset = 0.0;        // radians, mean(ours - reference)
  double rmse_offset_removed = 0.0;  // radians, RMS of (ours - reference - offset)
  double max_abs_difference = 0.0;   // radians, max |ours - reference|
};

// One trial converted in memory.
struct ConvertedTrial {
  ConvertTrial input;
  MarkerSet marker_set;
  std::optional<SubjectScaling> scaling;  // empty when a model was given
  IkTrialResult ik;
  // With ConvertTrial::reference: the file as read, its knee sign's label (the SourceModelTable()
  // entry named or legtrack's own header; with "auto" on another program's file what decided, e.g.
  // "auto: negative in flexion, median knee angle -31.2 deg", not a model's name), and the
  // comparison (CompareWithStorage over all its rows; joints it lacks are left out).
  std::optional<OpenSimStorage> reference;
  std::string reference_model;
  bool reference_knee_flexion_negative = false;
  std::vector<JointComparison> reference_comparison;
};

// A trial's files as read (ReadConvertTrials), what the conversion works on: a caller that looks at
// the recordings before converting them (ChooseAddBioLumbar) hands these on, and no file is read twice.
struct ConvertTrialInput {
  ConvertTrialInput() = default;  // not an aggregate: `{{trial, static}}` stays a ConvertTrial list
  ConvertTrial files;
  MarkerRecording recording;
  // The static trial's recording, one object for all the trials naming the same file; null without one.
  std::shared_ptr<const MarkerRecording> static_recording;
  // The reference as read (it has a time column, rows and one of our joints' columns); empty without one.
  std::optional<OpenSimStorage> reference;
  // SHA-256 of the trial's, the reference's and the static trial's bytes, the very bytes parsed (each file
  // is read once), for the run record (convert.yaml, training.csv): RunConvert reads none of these files
  // itself. Empty without a reference or static trial.
  std::string sha256;
  std::string reference_sha256;
  std::string static_sha256;
};

// Reads every trial's files, each file once (a static trial shared by several trials is read once).
// InputError for unreadable files; a reference that is missing, has no time column, no rows or none
// of our joints' columns (kJointNames), each naming the file.
std::vector<ConvertTrialInput> ReadConvertTrials(const std::vector<ConvertTrial>& trials,
                                                 const RecordingReadOptions& read = {});

// Scales (unless `model` is given) and solves one trial, and compares it with its reference.
// InputError for a recording matching no set, markers far too small or large for a person in the
// recording's stated unit (the trial's or its static trial's: the 90th percentile over frames of the
// diagonal of the box around the set's markers outside 0.25-4 m, naming the unit that fits), a static
// trial lacking a landmark, bad options, no frame solved (naming why, FlagReasonSummary), a reference
// with no row within the trial's unflagged frames.
ConvertedTrial ConvertOneTrial(const ConvertTrialInput& trial, const ConvertOptions& options,
                               const LegModel* model = nullptr, const MarkerKinematics* kinematics = nullptr);
// The same from the files (ReadConvertTrials with options.read, then the above).
ConvertedTrial ConvertOneTrial(const ConvertTrial& trial, const ConvertOptions& options, const LegModel* model = nullptr,
                               const MarkerKinematics* kinematics = nullptr);

struct ConvertTrialSummary {
  std::string trial;
  std::string static_trial;  // "" when scaled from the trial itself or a model was given
  std::string marker_set;
  std::optional<ScalingSummary> scaling;
  IkSummary ik;
  FlagReasonSummary flag_reasons;  // why its frames were flagged (capture/flag_reasons.h)
  int num_training_samples = 0;
  std::string reference;        // file name, "" without one
  std::string reference_model;  // its knee sign's label (ConvertedTrial::reference_model)
  std::vector<JointComparison> reference_comparison;
};

struct ConvertSummary {
  std::vector<ConvertTrialSummary> trials;
  int num_training_samples = 0;
  double sigma = 0.0;  // radians (0 when no prior was written)
  // Whether training.csv and prior.yaml were written (ConvertOptions::write_prior); without them the
  // table shows no training samples.
  bool prior_written = true;
  // The terminal table: one row per trial (frames, flagged, marker RMS and max in mm of the fitted
  // markers, of the excluded ones apart, static fit), its footnote, then under "why flagged:" a line
  // per trial with flagged frames (FlagReasonSummary::BriefReport: the top 3 reasons, their frames and
  // what to do; nothing when no frame is flagged), then per trial with a reference its comparison
  // (degrees).
  std::string Table() const;
};

// Converts every trial and writes the outputs listed in the file comment.
ConvertSummary RunConvert(const std::vector<ConvertTrialInput>& trials, const ConvertOptions& options,
                          const LegModel* model = nullptr, const MarkerKinematics* kinematics = nullptr);
// The same from the files: ReadConvertTrials(trials, options.read), then the above.
ConvertSummary RunConvert(const std::vector<ConvertTrial>& trials, const ConvertOptions& options,
                          const LegModel* model = nullptr, const MarkerKinematics* kinematics = nullptr);

// ---- The lumbar joint of AddBiomechanics' IK -----------------------------------------------------

// AddBiomechanics' IK's default for the lumbar joint (ConvertRequest::addbio_ik; free_lumbar and
// lock_lumbar override it). AddBiomechanics' IK fits the whole body, the trunk through a free lumbar joint, so
// the lumbar joint is free when the model has one to free (HasFreeableLumbar of `summary`, the model
// read WITHOUT WithFreeLumbar) and every trial records at least `kMinTorsoMarkers` of the model's
// torso markers (TorsoMarkers; recorded: a column of that name with a valid sample), else locked; the
// reason names the markers or what is missing (the model's lumbar joint, or the first trial short of
// torso markers and the ones it has). `trials`: as read for RunConvert (ReadConvertTrials).
inline constexpr int kMinTorsoMarkers = 2;  // 3 lumbar rotations about its centre: 2 points off it, as a thigh's
LumbarChoice ChooseAddBioLumbar(const OsimReadSummary& summary, const std::vector<ConvertTrialInput>& trials);

// ---- Comparison with a reference (a trial's reference, the tests and the report) ----------------

// The comparison as `<stem>_vs_reference.csv` text: a header, then per joint joint, num_rows, rmse,
// rmse_offset_removed, offset, max_abs_difference (radians).
std::string JointComparisonCsv(const std::vector<JointComparison>& rows);
// The comparison as a terminal table in degrees, one row per joint, lines indented by `indent`.
std::string JointComparisonTable(const std::vector<JointComparison>& rows, const std::string& indent = "  ");

// The reference as angle columns in OUR signs: `knee_flexion_negative` flips knee_angle_* (gait2354,
// Hamner); `in_degrees` from the storage. Joints the reference lacks are skipped.
std::vector<JointComparison> CompareWithStorage(const IkTrialResult& ours, const OpenSimStorage& reference,
                                                bool knee_flexion_negative, double start_time = -1e300,
                                                double end_time = 1e300);

// Against Vicon Plug-in Gait angles stored in the C3D (e.g. RHipAngles, RKneeAngles, RAnkleAngles,
// or with a "V" suffix): X components as hip flexion, knee flexion, ankle dorsiflexion (deg, PiG's
// signs agree with ours for these three). Frame-aligned with the recording.
std::vector<JointComparison> CompareWithPlugInGait(const IkTrialResult& ours, const MarkerRecording& recording);

}  // namespace legtrack
