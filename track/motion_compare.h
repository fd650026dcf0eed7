// Comparing a tracked motion with a reference motion: the two read into one form, aligned in time
// (by timestamps, or by cross-correlating the knee angles where the clocks differ), the reference
// sampled at the tracked frames, and the per-joint and pelvis errors with the loss of track.
//
// Units: the motions hold radians, metres and seconds (core/joints.h names and signs); the error
// statistics are in degrees (joints, pelvis orientation) and metres (pelvis position), as reported.
// An error is tracked minus reference.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/joints.h"
#include "core/rigid.h"
#include "model/motion.h"

namespace legtrack {

// A motion as the evaluation sees it: joint angles in our names and signs, the joints it has, and the
// pelvis when it has one.
struct ComparedMotion {
  std::filesystem::path source;  // the file read (for messages and the report)
  // What the file was read as: "angles.csv", "legtrack .mot", "OpenSim .mot, knee sign as rajagopal ...".
  std::string format;
  std::vector<int> frames;          // frame number of each sample (angles.csv's; a .mot's row index from 0)
  std::vector<double> times;        // seconds, strictly increasing
  std::vector<JointAngles> angles;  // radians; a joint not present holds 0
  // Joint j is in the file and moves (a locked coordinate, e.g. gait2354's subtalar, counts as missing).
  std::array<bool, kNumJoints> present{};
  std::array<bool, kNumJoints> locked{};         // in the file, but constant (a locked coordinate)
  std::vector<Rigid3d> world_from_pelvis;        // one per sample, or empty: no pelvis in the file
  double sample_rate = 0.0;                      // Hz, from the times (frames - 1) / duration

  size_t NumFrames() const { return times.size(); }
  bool HasPelvis() const { return !world_from_pelvis.empty(); }
  double Duration() const { return times.empty() ? 0.0 : times.back() - times.front(); }
};

// Every joint of `motion` present, its pelvis too; `source` and `format` as given.
ComparedMotion ComparedMotionFromMotion(const Motion& motion, const std::filesystem::path& source,
                                        const std::string& format);

// Reads a motion file: an angles CSV (model/motion_io.h ReadMotionCsv: every joint and the pelvis), or
// an OpenSim .mot/.sto, read once: the joints through the training-set reader (prior/training_set.h
// ParseAngleRecording: names, the knee sign by `source_model` through SourceModelTable(), "auto" for
// legtrack's own files by their header and others by the median knee angle; locked coordinates
// marked), the pelvis from pelvis_tilt/list/rotation/tx/ty/tz when all six are there (OpenSim's Y-up
// ground, model/motion_io.h WorldFromPelvisFromOpenSim). InputError naming the file for a missing or
// unreadable file, another extension, or what those readers refuse; fewer than 2 frames too.
ComparedMotion ReadComparedMotion(const std::filesystem::path& path, const std::string& source_model = "auto");

// How the tracked times are matched to the reference's.
enum class TimeAlignment {
  kAuto,   // "auto": by timestamps, unless they overlap on less than min_overlap of the tracked frames
  kTime,   // "time": by timestamps (lag 0)
  kXcorr,  // "xcorr": the lag that best correlates the knee angles
};
std::string TimeAlignmentToString(TimeAlignment alignment);
TimeAlignment StringToTimeAlignment(const std::string& name, const std::string& where);

struct AlignmentOptions {
  TimeAlignment align = TimeAlignment::kAuto;
  // The cross-correlation's lag range, seconds: lags in [-max_lag, max_lag]. 0 (default): every lag
  // that leaves min_overlap of the tracked frames on the reference. >= 0; shorter than both motions.
  double max_lag = 0.0;
  // The share of the tracked frames that must fall inside the reference's time range, in (0, 1]:
  // below it auto aligns by cross-correlation, and the cross-correlation skips such lags. Default 0.5.
  double min_overlap = 0.5;
};

struct Alignment {
  TimeAlignment method = TimeAlignment::kTime;  // kTime or kXcorr, what was done
  // reference time = tracked time + lag, seconds; lag_frames = lag x the tracked rate.
  double lag = 0.0;
  double lag_frames = 0.0;
  // The mean over the knees of the correlation coefficient at the lag (xcorr only; NaN for kTime).
  double correlation = 0.0;
  // The share of tracked frames at lag 0 inside the reference's time range.
  double overlap_at_zero_lag = 0.0;
  std::string reason;  // why this method ("asked with --align xcorr", "auto: the timestamps overlap on ...")
};

// The alignment of `tracked` to `reference`. InputError (naming both files) for: a max_lag not
// shorter than either motion; xcorr without a knee in both, or with knees that do not move; no lag
// (xcorr) that overlaps min_overlap of the tracked frames.
Alignment AlignInTime(const ComparedMotion& tracked, const ComparedMotion& reference, const AlignmentOptions& options);

// The reference at the tracked frames whose time + lag lies inside the reference's time range (never
// extrapolated; a tracked time within 1% of a reference frame interval beyond an end counts as at the
// end): linear in the angles and positions, along the geodesic in the pelvis rotation.
struct SampledReference {
  std::vector<int> tracked_index;         // index into the tracked motion's frames
  std::vector<double> reference_time;     // tracked time + lag
  std::vector<JointAngles> angles;
  std::vector<Rigid3d> world_from_pelvis;  // empty when the reference has no pelvis
};
// `with_pelvis` false: the angles only (the cross-correlation's many lags).
SampledReference SampleReference(const ComparedMotion& reference, const std::vector<double>& tracked_times, double lag,
                                 bool with_pelvis = true);

// Statistics of one error signal e_i (tracked - reference) over the frames compared.
struct ErrorStatistics {
  int frames = 0;
  double rmse = 0.0;                 // sqrt(mean e^2)
  double max_abs = 0.0;              // max |e|
  double bias = 0.0;                 // mean e
  double offset_removed_rmse = 0.0;  // the standard deviation of e (population): the RMSE with the bias removed
};
ErrorStatistics StatisticsOf(const std::vector<double>& errors);

// Frames where either knee is off by more than the threshold.
struct LossOfTrack {
  bool lost = false;
  int first_frame = -1;       // the tracked frame number where it first happens
  double first_time = 0.0;    // its time, seconds
  int frames_over = 0;        // how many compared frames are over
  std::vector<std::pair<int, int>> ranges;  // runs of consecutive frames over: first, last frame number
};

struct JointEvaluation {
  int joint = 0;  // index into kJointNames
  ErrorStatistics degrees;
};

// One tracked run against the reference.
struct RunEvaluation {
  std::string label;
  std::filesystem::path source;
  std::string format;
  Alignment alignment;
  int tracked_frames = 0;
  int compared_frames = 0;
  std::vector<JointEvaluation> joints;         // joints in both, kJointNames order
  std::vector<std::string> missing_in_tracked;   // joints the reference has and the tracked run lacks
  std::vector<std::string> missing_in_reference;  // joints the tracked run has and the reference lacks (or locks)
  double mean_rmse = 0.0;                      // degrees, mean of the joints' RMSE
  bool pelvis = false;                         // both have the pelvis
  ErrorStatistics pelvis_distance;             // metres, of |p_tracked - p_reference| (bias = mean distance)
  std::array<ErrorStatistics, 3> pelvis_axis;  // metres, per world axis x, y, z
  ErrorStatistics pelvis_orientation;          // degrees, the angle of R_reference^T R_tracked
  double loss_threshold = 0.0;                 // degrees, the knee error that counts as lost
  LossOfTrack loss;
  // Per compared frame: the frame number, times, the joint errors (degrees; NaN for a joint not
  // compared), the pelvis distance (m) and orientation error (deg) (NaN without the pelvis).
  std::vector<int> frame;
  std::vector<double> time, reference_time;
  std::vector<JointAngles> joint_error;
  std::vector<double> pelvis_distance_error, pelvis_orientation_error;

  // The knee RMSE (degrees) of a side, or NaN when that knee is not compared.
  double RmseOf(int joint) const;
};

// Compares `tracked` with `reference` at `alignment`'s lag. InputError (naming both files) when they
// have no joint in common or fewer than 2 tracked frames fall inside the reference's time range.
// `loss_threshold_deg` (> 0): the knee error, degrees, beyond which the track counts as lost.
RunEvaluation EvaluateRun(const std::string& label, const ComparedMotion& tracked, const ComparedMotion& reference,
                          const Alignment& alignment, double loss_threshold_deg);

}  // namespace legtrack
