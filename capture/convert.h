// The library side of `legtrack-convert`: marker recordings -> marker set -> subject scaling (static
// trial) -> inverse kinematics -> joint angles, the training set and the Parzen prior.
//
//   legtrack-convert --out DIR [--marker-set NAME|FILE] [--static FILE]... [--model FILE]
//                    [--ik-setup FILE.xml] [--osim-reading opensim|nimble] TRIAL...
//
// writes, only after every input has been read and solved (bad input: InputError, nothing written):
//   DIR/<trial stem>.mot          OpenSim motion of the unflagged frames (degrees, OUR names and signs:
//                                 knee flexion positive; the pelvis in OpenSim's Y-up ground)
//   DIR/<trial stem>_markers.csv  per frame: frame, time, flagged, num_markers, rms_error, max_error
//                                 (m) and one <marker>_error column per IK marker (m, nan = missing
//                                 or rejected), then `rejected`: the markers whose sample was rejected
//                                 as a gap-edge outlier (capture/marker_outliers.h), ';'-separated;
//                                 the errors are over the markers used
//   DIR/<static stem>_model.yaml  the subject model (+ .ply mesh), model/model_io.h format (named
//                                 after the trial when scaled from it or with functional hip centres)
//   DIR/training.csv              the training set (prior/training_set.h CSV: joints in radians +
//                                 trial), every trial's unflagged frames resampled to the prior's rate;
//                                 static trials never enter it
//   DIR/prior.yaml                the prior (prior/prior_file.h) with its sigma (FLANN rule by default)
//                                 and samples in DIR/prior.samples.csv
//   DIR/convert.yaml              the resolved configuration, the program version and the summaries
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
#include <optional>
#include <string>
#include <vector>

#include "capture/inverse_kinematics.h"
#include "capture/marker_set.h"
#include "capture/recording_io.h"
#include "capture/scaling.h"
#include "core/opensim_storage.h"
#include "model/leg_model.h"
#include "prior/kernel_width.h"
#include "prior/training_set.h"

namespace legtrack {

struct ConvertTrial {
  std::filesystem::path trial;
  // Static calibration trial for scaling; empty = scale from the trial itself (see above).
  std::filesystem::path static_trial;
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
  ScalingOptions scaling;
  InverseKinematicsOptions ik;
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
  // Throws InputError naming the first invalid field.
  void Validate() const;
};

// One trial converted in memory.
struct ConvertedTrial {
  ConvertTrial input;
  MarkerSet marker_set;
  std::optional<SubjectScaling> scaling;  // empty when a model was given
  IkTrialResult ik;
};

// Reads, scales (unless `model` is given) and solves one trial. InputError for unreadable files, a
// recording matching no set, a static trial lacking a landmark, bad options.
ConvertedTrial ConvertOneTrial(const ConvertTrial& trial, const ConvertOptions& options, const LegModel* model = nullptr,
                               const MarkerKinematics* kinematics = nullptr);

struct ConvertTrialSummary {
  std::string trial;
  std::string static_trial;  // "" when scaled from the trial itself or a model was given
  std::string marker_set;
  std::optional<ScalingSummary> scaling;
  IkSummary ik;
  int num_training_samples = 0;
};

struct ConvertSummary {
  std::vector<ConvertTrialSummary> trials;
  int num_training_samples = 0;
  double sigma = 0.0;  // radians (0 when no prior was written)
  // The terminal table: one row per trial (frames, flagged, marker RMS and max in mm, static fit).
  std::string Table() const;
};

// Converts every trial and writes the outputs listed in the file comment.
ConvertSummary RunConvert(const std::vector<ConvertTrial>& trials, const ConvertOptions& options,
                          const LegModel* model = nullptr, const MarkerKinematics* kinematics = nullptr);

// ---- Comparison with a reference (used by the tests and the report) ----------------------------

// Per-joint agreement of our angles with a reference, over the reference's rows inside
// [start_time, end_time] that fall within unflagged frames of ours (ours interpolated linearly).
struct JointComparison {
  std::string joint;
  int num_samples = 0;
  double rmse = 0.0;          // radians, raw
  double offset = 0.0;        // radians, mean(ours - reference)
  double rmse_offset_removed = 0.0;  // radians, RMS of (ours - reference - offset)
};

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
