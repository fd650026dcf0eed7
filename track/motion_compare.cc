#include "track/motion_compare.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/opensim_storage.h"
#include "core/text.h"
#include "model/motion_io.h"
#include "prior/training_set.h"

namespace legtrack {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr EnumName<TimeAlignment> kTimeAlignmentNames[] = {
    {TimeAlignment::kAuto, "auto", "time, or xcorr where the clocks overlap too little"},
    {TimeAlignment::kTime, "time", "by timestamps"},
    {TimeAlignment::kXcorr, "xcorr", "by cross-correlating the knee angles"},
};

double RateOf(const std::vector<double>& times) {
  if (times.size() < 2 || !(times.back() > times.front())) return 0.0;
  return static_cast<double>(times.size() - 1) / (times.back() - times.front());
}

std::string Both(const ComparedMotion& tracked, const ComparedMotion& reference) {
  return tracked.source.string() + " against " + reference.source.string();
}

// The pelvis of an OpenSim storage (all six coordinates), or none.
std::vector<Rigid3d> PelvisOfStorage(const OpenSimStorage& storage) {
  const char* names[] = {"pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz"};
  int columns[6];
  for (int k = 0; k < 6; ++k) {
    columns[k] = storage.ColumnIndex(names[k]);
    if (columns[k] < 0) return {};
  }
  const double scale = storage.in_degrees ? 1.0 / kDegPerRad : 1.0;
  std::vector<Rigid3d> pelvis;
  pelvis.reserve(storage.NumRows());
  for (const auto& row : storage.rows) {
    OpenSimPelvis p;
    p.tilt = row[columns[0]] * scale;
    p.list = row[columns[1]] * scale;
    p.rotation = row[columns[2]] * scale;
    p.tx = row[columns[3]];
    p.ty = row[columns[4]];
    p.tz = row[columns[5]];
    pelvis.push_back(WorldFromPelvisFromOpenSim(p));
  }
  return pelvis;
}

ComparedMotion ReadOpenSimMotion(const std::filesystem::path& path, const std::string& source_model) {
  const std::string text = ReadFileToString(path);  // InputError naming the file when unreadable
  TrainingSetOptions read;
  read.source_model = source_model;
  const AngleRecording recording = ParseAngleRecording(text, path, read);
  ComparedMotion motion;
  motion.source = path;
  const std::string& model = recording.info.source_model;
  if (model == "legtrack") {
    motion.format = "legtrack .mot";
  } else if (model.starts_with("auto:")) {
    motion.format = "OpenSim .mot, knee sign as " + model.substr(5) + " (guessed from the median knee angle)";
  } else {
    motion.format = "OpenSim .mot, knee sign as " + model;
  }
  motion.times = recording.time;
  for (size_t i = 0; i < recording.angles.size(); ++i) {
    motion.frames.push_back(static_cast<int>(i));
    motion.angles.push_back(Eigen::Map<const JointAngles>(recording.angles[i].data()));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    motion.locked[j] = recording.present[j] && recording.locked[j];
    motion.present[j] = recording.present[j] && !recording.locked[j];
  }
  motion.world_from_pelvis = PelvisOfStorage(ParseOpenSimStorage(text, path));
  return motion;
}

// Index of the last sample at or before t (clamped to [0, n - 2]).
size_t SegmentOf(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  const size_t after = static_cast<size_t>(it - times.begin());
  return std::clamp<size_t>(after == 0 ? 0 : after - 1, 0, times.size() - 2);
}

// The tolerance beyond the reference's ends that still counts as at the end.
double EndTolerance(const ComparedMotion& reference) {
  return 0.01 * reference.Duration() / static_cast<double>(std::max<size_t>(reference.NumFrames() - 1, 1));
}

bool InsideReference(const ComparedMotion& reference, double t, double tolerance) {
  return t >= reference.times.front() - tolerance && t <= reference.times.back() + tolerance;
}

double OverlapShare(const ComparedMotion& tracked, const ComparedMotion& reference, double lag) {
  const double tolerance = EndTolerance(reference);
  int inside = 0;
  for (const double t : tracked.times) inside += InsideReference(reference, t + lag, tolerance) ? 1 : 0;
  return tracked.times.empty() ? 0.0 : static_cast<double>(inside) / static_cast<double>(tracked.times.size());
}

// Pearson's correlation of two equally long signals; NaN when either does not vary.
double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double mean_a = 0.0, mean_b = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    mean_a += a[i] / n;
    mean_b += b[i] / n;
  }
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - mean_a) * (b[i] - mean_b);
    aa += (a[i] - mean_a) * (a[i] - mean_a);
    bb += (b[i] - mean_b) * (b[i] - mean_b);
  }
  const double floor = 1e-12 * n;  // (radians^2): a knee that moves less than ~1e-6 rad does not correlate
  if (!(aa > floor) || !(bb > floor)) return kNaN;
  return ab / std::sqrt(aa * bb);
}

// The mean knee correlation at `lag`, or NaN when fewer than min_overlap of the tracked frames overlap.
double KneeCorrelationAt(const ComparedMotion& tracked, const ComparedMotion& reference, const std::vector<int>& knees,
                         double lag, double min_overlap) {
  const SampledReference sampled = SampleReference(reference, tracked.times, lag, /*with_pelvis=*/false);
  const size_t needed = static_cast<size_t>(std::ceil(min_overlap * static_cast<double>(tracked.NumFrames()) - 1e-9));
  if (sampled.tracked_index.size() < std::max<size_t>(needed, 3)) return kNaN;
  double sum = 0.0;
  for (const int j : knees) {
    std::vector<double> a, b;
    for (size_t k = 0; k < sampled.tracked_index.size(); ++k) {
      a.push_back(tracked.angles[sampled.tracked_index[k]](j));
      b.push_back(sampled.angles[k](j));
    }
    const double r = Correlation(a, b);
    if (std::isnan(r)) return kNaN;
    sum += r;
  }
  return sum / static_cast<double>(knees.size());
}

std::vector<int> KneesInBoth(const ComparedMotion& tracked, const ComparedMotion& reference) {
  std::vector<int> knees;
  for (const int j : {static_cast<int>(kKneeAngleR), static_cast<int>(kKneeAngleL)}) {
    if (tracked.present[j] && reference.present[j]) knees.push_back(j);
  }
  if (knees.empty()) {
    ThrowInputError(Both(tracked, reference), "aligning by cross-correlation needs a knee angle in both",
                    "Give motions with knee_angle_r or knee_angle_l, or align by time (--align time)");
  }
  return knees;
}

// The cross-correlation's lag: the best whole tracked frame, refined by a parabola through its neighbours.
Alignment CrossCorrelate(const ComparedMotion& tracked, const ComparedMotion& reference,
                         const AlignmentOptions& options) {
  const std::vector<int> knees = KneesInBoth(tracked, reference);
  const double step = 1.0 / tracked.sample_rate;
  double lo = reference.times.front() - tracked.times.back();
  double hi = reference.times.back() - tracked.times.front();
  if (options.max_lag > 0.0) {
    lo = std::max(lo, -options.max_lag);
    hi = std::min(hi, options.max_lag);
  }
  const long first = static_cast<long>(std::ceil(lo / step - 1e-9));
  const long last = static_cast<long>(std::floor(hi / step + 1e-9));
  std::vector<double> score;
  long best = -1;
  for (long k = first; k <= last; ++k) {
    score.push_back(KneeCorrelationAt(tracked, reference, knees, static_cast<double>(k) * step, options.min_overlap));
    const long i = k - first;
    if (!std::isnan(score.back()) && (best < 0 || score.back() > score[best])) best = i;
  }
  if (best < 0) {
    ThrowInputError(Both(tracked, reference),
                    "no lag" + std::string(options.max_lag > 0.0 ? " within max_lag " + FormatDouble(options.max_lag) + " s" : "") +
                        " overlaps " + FormatDouble(100.0 * options.min_overlap) +
                        "% of the tracked frames with moving knees in both",
                    "Check that the files hold the same trial, or lower --min-overlap / widen --max-lag");
  }
  double offset = 0.0;
  if (best > 0 && best + 1 < static_cast<long>(score.size()) && !std::isnan(score[best - 1]) &&
      !std::isnan(score[best + 1])) {
    const double curvature = score[best - 1] - 2.0 * score[best] + score[best + 1];
    if (curvature < 0.0) offset = std::clamp(0.5 * (score[best - 1] - score[best + 1]) / curvature, -0.5, 0.5);
  }
  Alignment alignment;
  alignment.method = TimeAlignment::kXcorr;
  alignment.lag = (static_cast<double>(first + best) + offset) * step;
  alignment.correlation = KneeCorrelationAt(tracked, reference, knees, alignment.lag, options.min_overlap);
  const double whole = static_cast<double>(first + best) * step;
  if (std::isnan(alignment.correlation) ||
      OverlapShare(tracked, reference, alignment.lag) < OverlapShare(tracked, reference, whole)) {
    // The refinement would lose an end frame: keep the whole frame.
    alignment.lag = whole;
    alignment.correlation = score[best];
  }
  return alignment;
}

void CheckLagRange(const ComparedMotion& tracked, const ComparedMotion& reference, const AlignmentOptions& options) {
  const double shorter = std::min(tracked.Duration(), reference.Duration());
  if (options.max_lag > 0.0 && options.max_lag >= shorter) {
    ThrowInputError(Both(tracked, reference),
                    "the lag search range max_lag = " + FormatDouble(options.max_lag) + " s is not shorter than the " +
                        "data (" + FormatDouble(tracked.Duration()) + " s tracked, " +
                        FormatDouble(reference.Duration()) + " s reference)",
                    "Give a max_lag below " + FormatDouble(shorter) + " s, or 0 for every lag that leaves enough overlap");
  }
}

Rigid3d Interpolate(const Rigid3d& a, const Rigid3d& b, double w) {
  const Eigen::Matrix3d rotation = a.rotation * ExpSO3(w * LogSO3(a.rotation.transpose() * b.rotation));
  return Rigid3d(rotation, (1.0 - w) * a.translation + w * b.translation);
}

double OrientationErrorDeg(const Rigid3d& tracked, const Rigid3d& reference) {
  return LogSO3(reference.rotation.transpose() * tracked.rotation).norm() * kDegPerRad;
}

LossOfTrack FindLossOfTrack(const RunEvaluation& run, double threshold_deg) {
  LossOfTrack loss;
  for (size_t k = 0; k < run.frame.size(); ++k) {
    bool over = false;
    for (const int j : {static_cast<int>(kKneeAngleR), static_cast<int>(kKneeAngleL)}) {
      over = over || std::abs(run.joint_error[k](j)) > threshold_deg;  // NaN (not compared) is never over
    }
    if (!over) continue;
    if (!loss.lost) {
      loss.lost = true;
      loss.first_frame = run.frame[k];
      loss.first_time = run.time[k];
    }
    ++loss.frames_over;
    if (!loss.ranges.empty() && loss.ranges.back().second + 1 == run.frame[k]) {
      loss.ranges.back().second = run.frame[k];
    } else {
      loss.ranges.emplace_back(run.frame[k], run.frame[k]);
    }
  }
  return loss;
}

// The joints in both, and those only one of the motions has.
void MatchJoints(const ComparedMotion& tracked, const ComparedMotion& reference, RunEvaluation* run) {
  for (int j = 0; j < kNumJoints; ++j) {
    if (tracked.present[j] && reference.present[j]) {
      run->joints.push_back({j, {}});
    } else if (reference.present[j]) {
      run->missing_in_tracked.emplace_back(kJointNames[j]);
    } else if (tracked.present[j]) {
      run->missing_in_reference.emplace_back(kJointNames[j]);
    }
  }
  if (run->joints.empty()) {
    std::vector<std::string> tracked_names, reference_names;
    for (int j = 0; j < kNumJoints; ++j) {
      if (tracked.present[j]) tracked_names.emplace_back(kJointNames[j]);
      if (reference.present[j]) reference_names.emplace_back(kJointNames[j]);
    }
    ThrowInputError(Both(tracked, reference), "no joint in common (tracked: " + Join(tracked_names) + "; reference: " +
                                                   (reference_names.empty() ? "none" : Join(reference_names)) + ")",
                    "Give a reference with joint angles named as in core/joints.h (e.g. knee_angle_r)");
  }
}

// The per-frame errors of the compared frames.
void FillErrorCurves(const ComparedMotion& tracked, const SampledReference& sampled, RunEvaluation* run) {
  const bool pelvis = run->pelvis;
  for (size_t k = 0; k < sampled.tracked_index.size(); ++k) {
    const int i = sampled.tracked_index[k];
    run->frame.push_back(tracked.frames[i]);
    run->time.push_back(tracked.times[i]);
    run->reference_time.push_back(sampled.reference_time[k]);
    JointAngles error = JointAngles::Constant(kNaN);
    for (const JointEvaluation& je : run->joints) {
      error(je.joint) = (tracked.angles[i](je.joint) - sampled.angles[k](je.joint)) * kDegPerRad;
    }
    run->joint_error.push_back(error);
    run->pelvis_distance_error.push_back(
        pelvis ? (tracked.world_from_pelvis[i].translation - sampled.world_from_pelvis[k].translation).norm() : kNaN);
    run->pelvis_orientation_error.push_back(
        pelvis ? OrientationErrorDeg(tracked.world_from_pelvis[i], sampled.world_from_pelvis[k]) : kNaN);
  }
}

void ComputeStatistics(const ComparedMotion& tracked, const SampledReference& sampled, RunEvaluation* run) {
  double sum = 0.0;
  for (JointEvaluation& je : run->joints) {
    std::vector<double> e;
    for (const JointAngles& error : run->joint_error) e.push_back(error(je.joint));
    je.degrees = StatisticsOf(e);
    sum += je.degrees.rmse;
  }
  run->mean_rmse = sum / static_cast<double>(run->joints.size());
  if (!run->pelvis) return;
  run->pelvis_distance = StatisticsOf(run->pelvis_distance_error);
  run->pelvis_orientation = StatisticsOf(run->pelvis_orientation_error);
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> e;
    for (size_t k = 0; k < sampled.tracked_index.size(); ++k) {
      e.push_back(tracked.world_from_pelvis[sampled.tracked_index[k]].translation(axis) -
                  sampled.world_from_pelvis[k].translation(axis));
    }
    run->pelvis_axis[axis] = StatisticsOf(e);
  }
}

}  // namespace

std::string TimeAlignmentToString(TimeAlignment alignment) { return EnumToName(kTimeAlignmentNames, alignment); }

TimeAlignment StringToTimeAlignment(const std::string& name, const std::string& where) {
  return EnumFromName(kTimeAlignmentNames, name, where, "time alignment");
}

ComparedMotion ComparedMotionFromMotion(const Motion& motion, const std::filesystem::path& source,
                                        const std::string& format) {
  ComparedMotion out;
  out.source = source;
  out.format = format;
  out.times = motion.times;
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    out.frames.push_back(motion.first_frame + static_cast<int>(i));
    out.angles.push_back(motion.poses[i].angles);
    out.world_from_pelvis.push_back(motion.poses[i].world_from_pelvis);
  }
  out.present.fill(true);
  out.sample_rate = RateOf(out.times);
  return out;
}

ComparedMotion ReadComparedMotion(const std::filesystem::path& path, const std::string& source_model) {
  const std::string extension = Lower(path.extension().string());
  if (!std::filesystem::is_regular_file(path)) {
    ThrowInputError(path.string(), std::filesystem::exists(path) ? "is not a file" : "no such file",
                    "Give an angles CSV (angles.csv) or an OpenSim .mot/.sto");
  }
  ComparedMotion motion;
  if (extension == ".csv") {
    motion = ComparedMotionFromMotion(ReadMotionCsv(path), path, "angles.csv");
  } else if (extension == ".mot" || extension == ".sto") {
    motion = ReadOpenSimMotion(path, source_model);
  } else {
    ThrowInputError(path.string(), "unknown motion file type '" + extension + "'",
                    "Give an angles CSV (angles.csv) or an OpenSim .mot/.sto");
  }
  if (motion.NumFrames() < 2) {
    ThrowInputError(path.string(), "has " + CountOf(motion.NumFrames(), "frame") + "; at least 2 are needed",
                    "Give the whole motion");
  }
  motion.sample_rate = RateOf(motion.times);
  return motion;
}

Alignment AlignInTime(const ComparedMotion& tracked, const ComparedMotion& reference, const AlignmentOptions& options) {
  CheckLagRange(tracked, reference, options);
  const double overlap = OverlapShare(tracked, reference, 0.0);
  const bool xcorr = options.align == TimeAlignment::kXcorr ||
                     (options.align == TimeAlignment::kAuto && overlap < options.min_overlap);
  Alignment alignment;
  if (xcorr) {
    alignment = CrossCorrelate(tracked, reference, options);
  } else {
    alignment.correlation = kNaN;
  }
  alignment.overlap_at_zero_lag = overlap;
  alignment.lag_frames = alignment.lag * tracked.sample_rate;
  const std::string share = FormatDouble(std::round(1000.0 * overlap) / 10.0) + "% of the tracked frames";
  if (options.align != TimeAlignment::kAuto) {
    alignment.reason = "asked with --align " + TimeAlignmentToString(options.align);
  } else {
    alignment.reason = "auto: the timestamps overlap on " + share + (xcorr ? ", below " : ", at least ") +
                       FormatDouble(100.0 * options.min_overlap) + "%";
  }
  return alignment;
}

SampledReference SampleReference(const ComparedMotion& reference, const std::vector<double>& tracked_times, double lag,
                                 bool with_pelvis) {
  SampledReference out;
  const double tolerance = EndTolerance(reference);
  const std::vector<double>& rt = reference.times;
  for (size_t i = 0; i < tracked_times.size(); ++i) {
    const double t = tracked_times[i] + lag;
    if (!InsideReference(reference, t, tolerance)) continue;
    const double clamped = std::clamp(t, rt.front(), rt.back());
    const size_t s = SegmentOf(rt, clamped);
    const double w = std::clamp((clamped - rt[s]) / (rt[s + 1] - rt[s]), 0.0, 1.0);
    out.tracked_index.push_back(static_cast<int>(i));
    out.reference_time.push_back(t);
    out.angles.push_back((1.0 - w) * reference.angles[s] + w * reference.angles[s + 1]);
    if (with_pelvis && reference.HasPelvis()) {
      out.world_from_pelvis.push_back(Interpolate(reference.world_from_pelvis[s], reference.world_from_pelvis[s + 1], w));
    }
  }
  return out;
}

ErrorStatistics StatisticsOf(const std::vector<double>& errors) {
  ErrorStatistics s;
  s.frames = static_cast<int>(errors.size());
  if (errors.empty()) return s;
  const double n = static_cast<double>(errors.size());
  double squares = 0.0;
  for (const double e : errors) {
    s.bias += e / n;
    squares += e * e;
    s.max_abs = std::max(s.max_abs, std::abs(e));
  }
  s.rmse = std::sqrt(squares / n);
  double variance = 0.0;
  for (const double e : errors) variance += (e - s.bias) * (e - s.bias) / n;
  s.offset_removed_rmse = std::sqrt(variance);
  return s;
}

double RunEvaluation::RmseOf(int joint) const {
  for (const JointEvaluation& je : joints) {
    if (je.joint == joint) return je.degrees.rmse;
  }
  return kNaN;
}

RunEvaluation EvaluateRun(const std::string& label, const ComparedMotion& tracked, const ComparedMotion& reference,
                          const Alignment& alignment, double loss_threshold_deg) {
  RunEvaluation run;
  run.label = label;
  run.source = tracked.source;
  run.format = tracked.format;
  run.alignment = alignment;
  run.tracked_frames = static_cast<int>(tracked.NumFrames());
  run.loss_threshold = loss_threshold_deg;
  MatchJoints(tracked, reference, &run);
  const SampledReference sampled = SampleReference(reference, tracked.times, alignment.lag);
  run.compared_frames = static_cast<int>(sampled.tracked_index.size());
  if (run.compared_frames < 2) {
    ThrowInputError(Both(tracked, reference),
                    "no overlapping time: " + CountOf(run.compared_frames, "tracked frame") + " of " +
                        std::to_string(run.tracked_frames) + " at " + FormatDouble(tracked.times.front() + alignment.lag) +
                        "-" + FormatDouble(tracked.times.back() + alignment.lag) + " s fall inside the reference's " +
                        FormatDouble(reference.times.front()) + "-" + FormatDouble(reference.times.back()) + " s",
                    "Give the reference of the same trial, or align by cross-correlation (--align xcorr)");
  }
  run.pelvis = tracked.HasPelvis() && reference.HasPelvis();
  FillErrorCurves(tracked, sampled, &run);
  ComputeStatistics(tracked, sampled, &run);
  run.loss = FindLossOfTrack(run, loss_threshold_deg);
  return run;
}

}  // namespace legtrack
