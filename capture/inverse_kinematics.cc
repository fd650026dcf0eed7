#include "capture/inverse_kinematics.h"

#include <ceres/ceres.h>

#include <Eigen/SVD>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "capture/marker_kinematics.h"
#include "capture/marker_set.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/rigid.h"
#include "model/kinematics.h"

namespace legtrack {

void InverseKinematicsOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& rule) { ThrowInputError("ik." + field, rule); };
  if (max_iterations < 1) fail("max_iterations", "must be >= 1, got " + std::to_string(max_iterations));
  if (!(function_tolerance > 0)) fail("function_tolerance", "must be > 0");
  if (!(parameter_tolerance > 0)) fail("parameter_tolerance", "must be > 0");
  if (!(gradient_tolerance > 0)) fail("gradient_tolerance", "must be > 0");
  if (min_markers_pelvis < 3) fail("min_markers_pelvis", "must be >= 3 (a rigid body needs 3 points)");
  if (min_markers_per_segment < 1) fail("min_markers_per_segment", "must be >= 1");
  for (const std::string& name : locked_joints) {
    if (JointIndexFromName(name) < 0) fail("locked_joints", "unknown joint '" + name + "'");
  }
  filter.Validate();
  gap_outliers.Validate();
}

std::string IkSummary::BriefReport() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << trial << ": " << num_frames << " frames, " << num_flagged << " flagged, " << num_not_converged
    << " not converged; marker RMS mean " << 1000 * mean_rms_error << " mm, worst frame " << 1000 * max_rms_error
    << " mm, max " << 1000 * max_error << " mm (" << max_error_marker << "); " << num_rejected_samples
    << " gap-edge samples rejected; " << mean_iterations
    << " iterations/frame, " << static_cast<int>(FramesPerSecond()) << " frames/s";
  return s.str();
}

Motion IkTrialResult::ToMotion() const {
  Motion motion;
  motion.times = times;
  for (const IkFrameResult& f : frames) motion.poses.push_back(f.pose);
  if (times.size() >= 2) motion.sample_rate = (times.size() - 1) / (times.back() - times.front());
  return motion;
}

namespace {

// Residuals 3 x M: sqrt(w_i) (marker_i(pose) - measured_i), zero rows for missing markers.
// Parameter blocks: root (dt[3], dr[3]) and the 12 angles.
class MarkerCost final : public ceres::CostFunction {
 public:
  MarkerCost(std::unique_ptr<MarkerKinematics> kinematics, const std::vector<int>& model_markers)
      : kinematics_(std::move(kinematics)), ids_(model_markers), points_(ids_.size()), jacobians_(ids_.size()),
        sqrt_weight_(ids_.size(), 0.0), measured_(ids_.size(), Eigen::Vector3d::Zero()) {
    set_num_residuals(3 * static_cast<int>(ids_.size()));
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(kNumJoints);
  }

  // Per frame: the warm start and the measured markers (weight 0 = missing).
  void SetReference(const Rigid3d& world_from_pelvis_ref) { ref_ = world_from_pelvis_ref; }
  void SetMeasured(int i, const Eigen::Vector3d& p, double sqrt_weight) {
    measured_[i] = p;
    sqrt_weight_[i] = sqrt_weight;
  }
  const Rigid3d& reference() const { return ref_; }

  // The pose for a root delta and angles.
  LegPose PoseOf(const double* root, const double* angles) const {
    LegPose pose;
    const Eigen::Map<const Eigen::Vector3d> dt(root), dr(root + 3);
    pose.world_from_pelvis.rotation = ExpSO3(dr) * ref_.rotation;
    pose.world_from_pelvis.translation = ref_.translation + dt;
    pose.angles = Eigen::Map<const JointAngles>(angles);
    return pose;
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> dt(parameters[0]), dr(parameters[0] + 3);
    const Eigen::Matrix3d rotation = ExpSO3(dr) * ref_.rotation;
    PoseParameters q;
    const Eigen::Vector3d r = LogSO3(rotation);
    q.segment<3>(0) = ref_.translation + dt;
    q.segment<3>(3) = r;
    q.segment<kNumJoints>(6) = Eigen::Map<const JointAngles>(parameters[1]);
    const bool want_jacobians = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
    kinematics_->LinearizeMarkers(q, ids_, points_,
                                  want_jacobians ? std::span<PointPoseJacobian>(jacobians_) : std::span<PointPoseJacobian>());
    // d(stored r)/d(dr): Exp(r) = Exp(dr) R_ref, so J_l(r) d(r) = J_l(dr) d(dr).
    Eigen::Matrix3d dr_map = Eigen::Matrix3d::Identity();
    if (want_jacobians) dr_map = LeftJacobianInverseSO3(r) * LeftJacobianSO3(dr);
    const int n = static_cast<int>(ids_.size());
    for (int i = 0; i < n; ++i) {
      const double w = sqrt_weight_[i];
      Eigen::Map<Eigen::Vector3d>(residuals + 3 * i) = w * (points_[i] - measured_[i]);
      if (!want_jacobians) continue;
      const PointPoseJacobian& J = jacobians_[i];
      if (jacobians[0] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> Jr(jacobians[0] + 18 * i);
        Jr.leftCols<3>() = w * J.leftCols<3>();
        Jr.rightCols<3>() = w * J.block<3, 3>(0, 3) * dr_map;
      }
      if (jacobians[1] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 3, kNumJoints, Eigen::RowMajor>> Ja(jacobians[1] + 3 * kNumJoints * i);
        Ja = w * J.rightCols<kNumJoints>();
      }
    }
    return true;
  }

  // Marker positions of the last evaluation.
  const std::vector<Eigen::Vector3d>& points() const { return points_; }

 private:
  std::unique_ptr<MarkerKinematics> kinematics_;  // evaluated in the const Evaluate: its buffers are mutable state
  std::vector<int> ids_;
  mutable std::vector<Eigen::Vector3d> points_;
  mutable std::vector<PointPoseJacobian> jacobians_;
  std::vector<double> sqrt_weight_;
  std::vector<Eigen::Vector3d> measured_;
  Rigid3d ref_;
};

// The segment a marker's count goes to (talus markers count with the foot below it).
int CountingSegment(const LegModel& model, int segment) {
  const std::string& name = model.segment_name(segment);
  if (name.rfind("talus", 0) == 0) {
    for (int s = 0; s < model.num_segments(); ++s) {
      if (model.segment_parent(s) == segment) return s;
    }
  }
  return segment;
}

}  // namespace

struct InverseKinematics::Impl {
  const LegModel& model;
  std::vector<IkMarker> markers;
  InverseKinematicsOptions options;
  MarkerCost* cost = nullptr;  // owned by problem
  std::unique_ptr<ceres::Problem> problem;
  double root[6] = {0, 0, 0, 0, 0, 0};
  double angles[kNumJoints] = {};
  ceres::Solver::Options solver_options;
  ceres::Solver::Summary solver_summary;
  // Per segment: index for counting, how many IK markers the set puts there, and the requirement.
  std::vector<int> marker_count_segment;
  std::vector<int> defined_per_segment, required_per_segment, valid_per_segment;
  std::vector<bool> locked;
  std::vector<double> residuals;  // 3 x markers, for the final evaluation

  Impl(const LegModel& m, std::vector<IkMarker> mk, const InverseKinematicsOptions& o)
      : model(m), markers(std::move(mk)), options(o) {}
};

InverseKinematics::InverseKinematics(const LegModel& model, std::vector<IkMarker> markers,
                                     const InverseKinematicsOptions& options, const MarkerKinematics* kinematics)
    : impl_(std::make_unique<Impl>(model, std::move(markers), options)) {
  options.Validate();
  Impl& d = *impl_;
  std::vector<int> ids;
  for (const IkMarker& m : d.markers) {
    LEGTRACK_CHECK(m.model_marker >= 0 && m.model_marker < model.num_markers()) << "IK marker " << m.name;
    LEGTRACK_CHECK(m.weight > 0) << "IK marker " << m.name;
    ids.push_back(m.model_marker);
  }
  LEGTRACK_CHECK(!ids.empty());
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  d.problem = std::make_unique<ceres::Problem>(problem_options);
  if (kinematics != nullptr) {
    LEGTRACK_CHECK(kinematics->num_markers() == model.num_markers())
        << kinematics->Describe() << " has " << kinematics->num_markers() << " markers, the model " << model.num_markers();
  }
  d.cost = new MarkerCost(kinematics ? kinematics->Clone() : std::make_unique<LegModelMarkerKinematics>(model), ids);
  d.problem->AddResidualBlock(d.cost, nullptr, d.root, d.angles);
  d.locked.assign(kNumJoints, false);
  std::vector<int> locked_indices;
  for (const std::string& name : options.locked_joints) {
    d.locked[JointIndexFromName(name)] = true;
    locked_indices.push_back(JointIndexFromName(name));
  }
  if (!locked_indices.empty()) {
    d.problem->SetManifold(d.angles, new ceres::SubsetManifold(kNumJoints, locked_indices));
  }
  if (options.use_joint_limits) {
    for (int j = 0; j < kNumJoints; ++j) {
      d.problem->SetParameterLowerBound(d.angles, j, model.joint_limits()[j].lower);
      d.problem->SetParameterUpperBound(d.angles, j, model.joint_limits()[j].upper);
    }
  }
  ceres::Solver::Options& so = d.solver_options;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;

  d.marker_count_segment.resize(d.markers.size());
  d.defined_per_segment.assign(model.num_segments(), 0);
  for (size_t i = 0; i < d.markers.size(); ++i) {
    d.marker_count_segment[i] = CountingSegment(model, model.marker_segment(d.markers[i].model_marker));
    ++d.defined_per_segment[d.marker_count_segment[i]];
  }
  d.required_per_segment.assign(model.num_segments(), 0);
  for (int s = 0; s < model.num_segments(); ++s) {
    const int want = s == 0 ? options.min_markers_pelvis : options.min_markers_per_segment;
    d.required_per_segment[s] = std::min(want, d.defined_per_segment[s]);
  }
  d.valid_per_segment.assign(model.num_segments(), 0);
  d.residuals.resize(3 * d.markers.size());
}

InverseKinematics::~InverseKinematics() = default;

const std::vector<IkMarker>& InverseKinematics::markers() const { return impl_->markers; }

void InverseKinematics::SolveFrame(std::span<const Eigen::Vector3d> measured, const LegPose& initial,
                                   IkFrameResult* result) {
  Impl& d = *impl_;
  const int n = static_cast<int>(d.markers.size());
  LEGTRACK_CHECK(static_cast<int>(measured.size()) == n);
  std::fill(d.valid_per_segment.begin(), d.valid_per_segment.end(), 0);
  int num_valid = 0;
  for (int i = 0; i < n; ++i) {
    const bool valid = measured[i].allFinite();
    d.cost->SetMeasured(i, valid ? measured[i] : Eigen::Vector3d::Zero(), valid ? std::sqrt(d.markers[i].weight) : 0.0);
    if (valid) {
      ++num_valid;
      ++d.valid_per_segment[d.marker_count_segment[i]];
    }
  }
  result->flagged = false;
  result->flag_reason.clear();
  for (int s = 0; s < d.model.num_segments(); ++s) {
    if (d.valid_per_segment[s] < d.required_per_segment[s]) {
      result->flagged = true;
      if (!result->flag_reason.empty()) result->flag_reason += "; ";
      result->flag_reason += d.model.segment_name(s) + " has " + std::to_string(d.valid_per_segment[s]) +
                             " of the " + std::to_string(d.required_per_segment[s]) + " markers needed";
    }
  }
  d.cost->SetReference(initial.world_from_pelvis);
  std::fill(d.root, d.root + 6, 0.0);
  const JointAngles start = d.options.use_joint_limits ? d.model.ClampToLimits(initial.angles) : initial.angles;
  for (int j = 0; j < kNumJoints; ++j) d.angles[j] = start[j];
  if (num_valid >= 3) {
    ceres::Solve(d.solver_options, d.problem.get(), &d.solver_summary);
    result->iterations = static_cast<int>(d.solver_summary.iterations.size()) - 1;
    result->converged = d.solver_summary.termination_type == ceres::CONVERGENCE;
    if (!d.solver_summary.IsSolutionUsable()) {
      result->flagged = true;
      result->flag_reason += (result->flag_reason.empty() ? "" : "; ") + std::string("solver: ") + d.solver_summary.message;
    }
  } else {
    result->iterations = 0;
    result->converged = false;
  }
  result->pose = d.cost->PoseOf(d.root, d.angles);
  // Marker positions at the solution (one more evaluation; cheap next to the solve).
  const double* params[2] = {d.root, d.angles};
  d.cost->Evaluate(params, d.residuals.data(), nullptr);
  result->marker_errors.resize(n);
  double sum_sq = 0, max_error = 0;
  int max_marker = -1, count = 0;
  for (int i = 0; i < n; ++i) {
    if (!measured[i].allFinite()) {
      result->marker_errors[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const double e = (d.cost->points()[i] - measured[i]).norm();
    result->marker_errors[i] = e;
    sum_sq += e * e;
    ++count;
    if (e > max_error) {
      max_error = e;
      max_marker = i;
    }
  }
  result->num_markers = count;
  result->rms_error = count ? std::sqrt(sum_sq / count) : std::numeric_limits<double>::quiet_NaN();
  result->max_error = max_error;
  result->max_error_marker = max_marker;
}

std::vector<IkMarker> IkMarkersForRecording(const LegModel& model, const MarkerSet& set,
                                            const MarkerRecording& recording) {
  const MarkerSetMatch match = MatchMarkerSet(set, recording, TrialKind::kDynamic);
  std::vector<IkMarker> out;
  for (size_t i = 0; i < set.markers.size(); ++i) {
    const MarkerSetEntry& e = set.markers[i];
    if (!e.UsedInIk()) continue;
    const int model_marker = model.MarkerIndex(e.name);
    if (model_marker < 0) continue;
    out.push_back(IkMarker{e.name, model_marker, match.recording_index[i], e.weight});
  }
  return out;
}

bool InitialPoseFromPelvis(const LegModel& model, const std::vector<IkMarker>& markers,
                           std::span<const Eigen::Vector3d> measured, LegPose* pose) {
  std::vector<Eigen::Vector3d> a, b;  // model (pelvis frame), measured (world)
  for (size_t i = 0; i < markers.size(); ++i) {
    if (model.marker_segment(markers[i].model_marker) != 0 || !measured[i].allFinite()) continue;
    a.push_back(model.marker(markers[i].model_marker).offset);
    b.push_back(measured[i]);
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  // Collinear markers leave the pelvis' rotation about their line to the SVD's choice: no start.
  RigidFitSummary fit;
  if (!FitRigidTransform(a, b, &R, &t, &fit) || !fit.IsSolutionUsable()) return false;
  pose->world_from_pelvis.rotation = R;
  pose->world_from_pelvis.translation = t;
  pose->angles = model.ClampToLimits(JointAngles::Zero());
  return true;
}

IkTrialResult SolveTrial(const LegModel& model, const MarkerSet& set, const MarkerRecording& recording,
                         const InverseKinematicsOptions& options, const MarkerKinematics* kinematics) {
  options.Validate();
  std::vector<IkMarker> markers = IkMarkersForRecording(model, set, recording);
  std::vector<int> columns;  // the IK markers' columns: only those are tested
  for (const IkMarker& m : markers) {
    if (m.recording_marker >= 0) columns.push_back(m.recording_marker);
  }
  // Copies of the recording only for the steps that change it.
  GapOutlierResult outliers;
  const MarkerRecording* cleaned = &recording;
  if (options.gap_outliers.enabled && !columns.empty()) {
    outliers = RejectGapOutliers(recording, options.gap_outliers, columns);
    cleaned = &outliers.cleaned;
  }
  MarkerRecording filtered_copy;
  if (options.filter.cutoff_hz > 0.0) filtered_copy = LowPassFilterMarkers(*cleaned, options.filter);
  const MarkerRecording& filtered = options.filter.cutoff_hz > 0.0 ? filtered_copy : *cleaned;
  // Markers the recording lacks stay in the list (always missing) so outputs have fixed columns.
  IkTrialResult result;
  for (const IkMarker& m : markers) result.marker_names.push_back(m.name);
  result.times = filtered.times();
  result.summary.trial = recording.source().filename().string();
  if (markers.empty()) {
    ThrowInputError(recording.source().string(), "no marker of set '" + set.name + "' is both in the model and usable in IK");
  }
  InverseKinematics ik(model, markers, options, kinematics);
  std::vector<std::vector<int>> rejected_in_frame(filtered.NumFrames());
  for (const RejectedSample& r : outliers.rejected) {
    for (size_t i = 0; i < markers.size(); ++i) {
      if (markers[i].recording_marker == r.marker) rejected_in_frame[r.frame].push_back(static_cast<int>(i));
    }
  }
  std::vector<Eigen::Vector3d> measured(markers.size());
  result.frames.resize(filtered.NumFrames());
  LegPose warm;
  bool have_warm = false;
  const auto t0 = std::chrono::steady_clock::now();
  double sum_rms = 0, sum_iterations = 0;
  int unflagged = 0;
  IkSummary& s = result.summary;
  for (int f = 0; f < filtered.NumFrames(); ++f) {
    for (size_t i = 0; i < markers.size(); ++i) {
      measured[i] = markers[i].recording_marker >= 0 ? filtered.Position(f, markers[i].recording_marker)
                                                     : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    }
    if (!have_warm) {
      if (!InitialPoseFromPelvis(model, markers, measured, &warm)) {
        IkFrameResult& r = result.frames[f];
        r.flagged = true;
        r.flag_reason = "too few pelvis markers to start (needs 3 not on one line)";
        r.marker_errors.assign(markers.size(), std::numeric_limits<double>::quiet_NaN());
        r.rms_error = r.max_error = std::numeric_limits<double>::quiet_NaN();
        r.rejected_markers = rejected_in_frame[f];
        s.num_rejected_samples += static_cast<int>(r.rejected_markers.size());
        ++s.num_flagged;
        continue;
      }
    }
    IkFrameResult& r = result.frames[f];
    ik.SolveFrame(measured, warm, &r);
    r.rejected_markers = rejected_in_frame[f];
    s.num_rejected_samples += static_cast<int>(r.rejected_markers.size());
    sum_iterations += r.iterations;
    if (!r.converged) ++s.num_not_converged;
    if (r.flagged) {
      ++s.num_flagged;
      // A frame without the pelvis restarts from the pelvis markers; otherwise keep the last good pose.
      if (r.flag_reason.rfind("pelvis", 0) == 0) have_warm = false;
      continue;
    }
    warm = r.pose;
    have_warm = true;
    ++unflagged;
    sum_rms += r.rms_error;
    s.max_rms_error = std::max(s.max_rms_error, r.rms_error);
    if (r.max_error > s.max_error) {
      s.max_error = r.max_error;
      s.max_error_marker = markers[r.max_error_marker].name + " @ t=" + FormatDouble(result.times[f]);
    }
  }
  s.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.num_frames = filtered.NumFrames();
  s.mean_rms_error = unflagged ? sum_rms / unflagged : 0.0;
  s.mean_iterations = s.num_frames ? sum_iterations / s.num_frames : 0.0;
  return result;
}

}  // namespace legtrack
