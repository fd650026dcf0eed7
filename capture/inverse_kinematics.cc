#include "capture/inverse_kinematics.h"

#include <ceres/ceres.h>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <limits>
#include <sstream>

#include "capture/marker_kinematics.h"
#include "capture/marker_set.h"
#include "capture/osim_model.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/rigid.h"
#include "core/text.h"
#include "model/kinematics.h"

namespace legtrack {

void InverseKinematicsOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("ik." + field + " = " + value, rule);
  };
  if (max_iterations < 1) fail("max_iterations", std::to_string(max_iterations), "must be >= 1");
  if (!(function_tolerance > 0)) fail("function_tolerance", FormatDouble(function_tolerance), "must be > 0");
  if (!(parameter_tolerance > 0)) fail("parameter_tolerance", FormatDouble(parameter_tolerance), "must be > 0");
  if (!(gradient_tolerance > 0)) fail("gradient_tolerance", FormatDouble(gradient_tolerance), "must be > 0");
  if (min_markers_pelvis < 3) {
    fail("min_markers_pelvis", std::to_string(min_markers_pelvis), "must be >= 3 (a rigid body needs 3 points)");
  }
  if (min_markers_per_segment < 1) fail("min_markers_per_segment", std::to_string(min_markers_per_segment), "must be >= 1");
  for (const std::string& name : locked_joints) {
    if (JointIndexFromName(name) < 0) fail("locked_joints", "'" + name + "'", "unknown joint");
  }
  filter.Validate();
  gap_outliers.Validate();
  joint_targets.Validate();
}

namespace {
constexpr EnumName<JointTargetEstimator> kJointTargetEstimatorNames[] = {
    {JointTargetEstimator::kFunctional, "functional", "SCoRE hip centres, hinge knee axes"},
    {JointTargetEstimator::kSphereCylinder, "sphere_cylinder", "AddBiomechanics' sphere / cylinder fits"},
};
constexpr EnumName<CylinderStartAxis> kCylinderStartAxisNames[] = {
    {CylinderStartAxis::kWorld, "world", "the joint's rotation axis in the world"},
    {CylinderStartAxis::kParentCoordinates, "parent_coordinates",
     "AddBiomechanics': the axis' parent-body coordinates as ground coordinates"},
};
}  // namespace

std::string CylinderStartAxisToString(CylinderStartAxis axis) { return EnumToName(kCylinderStartAxisNames, axis); }

CylinderStartAxis StringToCylinderStartAxis(const std::string& name, const std::string& where) {
  return EnumFromName(kCylinderStartAxisNames, name, where, "cylinder start axis");
}

std::string JointTargetEstimatorToString(JointTargetEstimator estimator) {
  return EnumToName(kJointTargetEstimatorNames, estimator);
}

JointTargetEstimator StringToJointTargetEstimator(const std::string& name, const std::string& where) {
  return EnumFromName(kJointTargetEstimatorNames, name, where, "joint target estimator");
}

void FunctionalJointTargetOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    ThrowInputError("ik.joint_targets." + field + " = " + FormatDouble(value), rule);
  };
  for (const auto& [name, w] : {std::pair<const char*, double>{"hip_centre_weight", hip_centre_weight},
                                {"knee_axis_weight", knee_axis_weight},
                                {"ankle_centre_weight", ankle_centre_weight}}) {
    if (!(w >= 0.0) || !std::isfinite(w)) fail(name, w, "must be a finite number >= 0");
  }
  if (!(min_knee_rotation_range > 0.0)) fail("min_knee_rotation_range", min_knee_rotation_range, "must be > 0");
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight)) fail("prior_weight", prior_weight, "must be a finite number >= 0");
  estimate.Validate();
  fit.Validate();
}

std::string IkFlagCause::ToString() const {
  const std::string missed = missing.empty() ? std::string() : " (missing " + Join(missing) + ")";
  switch (kind) {
    case Kind::kNoMarkers:
      return "no marker of the set seen";
    case Kind::kSegmentMarkers:
      return segment + " has " + std::to_string(num_seen) + " of the " + CountOf(num_needed, "marker") + " needed" + missed;
    case Kind::kPelvisStart:
      if (num_seen < num_needed) {
        return segment + " has " + std::to_string(num_seen) + " of the " + CountOf(num_needed, "marker") +
               " needed to place it" + missed;
      }
      return segment + " markers seen (" + std::to_string(num_seen) + ") lie on one line: it cannot be placed" + missed;
    case Kind::kSolver:
      return "solver: " + solver_message;
  }
  return "";
}

std::string IkFrameResult::FlagReason() const {
  return Join(flag_causes, "; ", [](const IkFlagCause& c) { return c.ToString(); });
}

bool IkFrameResult::LacksPelvis(const std::string& pelvis) const {
  return std::any_of(flag_causes.begin(), flag_causes.end(), [&](const IkFlagCause& c) {
    return c.kind == IkFlagCause::Kind::kNoMarkers || c.segment == pelvis;
  });
}

namespace {
constexpr EnumName<IkFlagCause::Kind> kFlagCauseKindNames[] = {
    {IkFlagCause::Kind::kNoMarkers, "no_markers"},
    {IkFlagCause::Kind::kSegmentMarkers, "segment_markers"},
    {IkFlagCause::Kind::kPelvisStart, "pelvis_start"},
    {IkFlagCause::Kind::kSolver, "solver"},
};
}  // namespace

std::string IkFlagCauseKindToString(IkFlagCause::Kind kind) { return EnumToName(kFlagCauseKindNames, kind); }
IkFlagCause::Kind StringToIkFlagCauseKind(const std::string& name, const std::string& where) {
  return EnumFromName(kFlagCauseKindNames, name, where, "flag cause kind");
}

std::string IkSummary::BriefReport() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << trial << ": " << CountOf(num_frames, "frame") << ", " << num_flagged << " flagged, " << num_not_converged
    << " not converged; marker RMS mean " << 1000 * mean_rms_error << " mm, worst frame " << 1000 * max_rms_error
    << " mm, max " << 1000 * max_error << " mm (" << max_error_marker << ")";
  if (num_excluded_markers > 0) {
    s << " over the fitted markers; the " << CountOf(num_excluded_markers, "excluded (not fitted) marker") << ": RMS mean "
      << 1000 * excluded_mean_rms_error << " mm, max " << 1000 * excluded_max_error << " mm ("
      << excluded_max_error_marker << ")";
  }
  s << "; " << CountOf(num_rejected_samples, "gap-edge sample") << " rejected; " << mean_iterations
    << " iterations/frame, " << static_cast<int>(FramesPerSecond()) << " frames/s";
  if (!joint_target_names.empty()) {
    s.precision(1);
    s << "; joint centres from their targets (RMS):";
    for (size_t k = 0; k < joint_target_names.size() && k < joint_target_rms.size(); ++k) {
      s << " " << joint_target_names[k] << " " << 1000 * joint_target_rms[k] << " mm";
    }
  }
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

// The root parameterisation shared by the costs (docs/METHODS.md#capture-inverse-kinematics-captureinverse_kinematicsh):
// the stored pose parameters for the parameter blocks (root delta dt, dr; the 12 angles) about the
// warm start `ref`, and with `dr_map` (when not null) d(stored r)/d(dr): Exp(r) = Exp(dr) R_ref, so
// J_l(r) d(r) = J_l(dr) d(dr).
PoseParameters StoredParameters(const Rigid3d& ref, double const* const* parameters, Eigen::Matrix3d* dr_map) {
  const Eigen::Map<const Eigen::Vector3d> dt(parameters[0]), dr(parameters[0] + 3);
  PoseParameters q;
  const Eigen::Vector3d r = LogSO3(ExpSO3(dr) * ref.rotation);
  q.segment<3>(0) = ref.translation + dt;
  q.segment<3>(3) = r;
  q.segment<kNumJoints>(6) = Eigen::Map<const JointAngles>(parameters[1]);
  if (dr_map != nullptr) *dr_map = LeftJacobianInverseSO3(r) * LeftJacobianSO3(dr);
  return q;
}

// Rows 3 row_block .. 3 row_block + 2 of both parameter blocks' Jacobians for a residual
// M (point - target), from the point's 3 x 18 Jacobian over the stored parameters. M is a 3 x 3 matrix
// or a scalar (a marker's square-root weight: no matrix product on the markers' hot path).
template <typename Scale>
void WriteResidualJacobian(const Scale& M, const PointPoseJacobian& J, const Eigen::Matrix3d& dr_map, int row_block,
                           double** jacobians) {
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> Jr(jacobians[0] + 18 * row_block);
    Jr.leftCols<3>() = M * J.leftCols<3>();
    Jr.rightCols<3>() = M * J.block<3, 3>(0, 3) * dr_map;
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, kNumJoints, Eigen::RowMajor>> Ja(jacobians[1] + 3 * kNumJoints * row_block);
    Ja = M * J.rightCols<kNumJoints>();
  }
}

// Residuals 3 x M: sqrt(w_i) (marker_i(pose) - measured_i), zero rows for missing markers.
// Parameter blocks: root (dt[3], dr[3]) and the 12 angles, and when the kinematics has extra
// coordinates (MarkerKinematics::num_extra_coordinates) a third block of those.
class MarkerCost final : public ceres::CostFunction {
 public:
  MarkerCost(std::unique_ptr<MarkerKinematics> kinematics, const std::vector<int>& model_markers)
      : kinematics_(std::move(kinematics)), ids_(model_markers), points_(ids_.size()), jacobians_(ids_.size()),
        sqrt_weight_(ids_.size(), 0.0), measured_(ids_.size(), Eigen::Vector3d::Zero()),
        num_extra_(kinematics_->num_extra_coordinates()) {
    set_num_residuals(3 * static_cast<int>(ids_.size()));
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(kNumJoints);
    if (num_extra_ > 0) mutable_parameter_block_sizes()->push_back(num_extra_);
  }
  int num_extra() const { return num_extra_; }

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
    const bool want_jacobians = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
    Eigen::Matrix3d dr_map = Eigen::Matrix3d::Identity();
    const PoseParameters q = StoredParameters(ref_, parameters, want_jacobians ? &dr_map : nullptr);
    const int n = static_cast<int>(ids_.size());
    const std::span<PointPoseJacobian> J = want_jacobians ? std::span<PointPoseJacobian>(jacobians_) : std::span<PointPoseJacobian>();
    double* J_extra = num_extra_ > 0 && jacobians != nullptr ? jacobians[2] : nullptr;
    if (num_extra_ == 0) {
      kinematics_->LinearizeMarkers(q, ids_, points_, J);
    } else {
      // The extra block's rows are the markers' 3 x num_extra Jacobians as the kinematics writes them.
      kinematics_->LinearizeMarkersWithExtra(q, std::span<const double>(parameters[2], num_extra_), ids_, points_, J,
                                             J_extra ? std::span<double>(J_extra, 3 * n * num_extra_) : std::span<double>());
    }
    for (int i = 0; i < n; ++i) {
      const double w = sqrt_weight_[i];
      Eigen::Map<Eigen::Vector3d>(residuals + 3 * i) = w * (points_[i] - measured_[i]);
      if (want_jacobians) WriteResidualJacobian(w, jacobians_[i], dr_map, i, jacobians);
      if (J_extra != nullptr) {
        for (int k = 0; k < 3 * num_extra_; ++k) J_extra[3 * num_extra_ * i + k] *= w;
      }
    }
    return true;
  }

  // Marker positions of the last evaluation.
  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  MarkerKinematics* kinematics() const { return kinematics_.get(); }

 private:
  std::unique_ptr<MarkerKinematics> kinematics_;  // evaluated in the const Evaluate: its buffers are mutable state
  std::vector<int> ids_;
  mutable std::vector<Eigen::Vector3d> points_;
  mutable std::vector<PointPoseJacobian> jacobians_;
  std::vector<double> sqrt_weight_;
  std::vector<Eigen::Vector3d> measured_;
  Rigid3d ref_;
  int num_extra_ = 0;
};

// Residuals 3 x K: sqrt(w_k) P_k (centre_k(pose) - point_k) for the K target joints (zero rows for a
// joint without a target this frame), P_k = I or I - a a^T (JointCentreTarget). Same parameter
// blocks and root parameterisation as MarkerCost.
class JointCentreCost final : public ceres::CostFunction {
 public:
  // `kinematics` is the marker cost's (not owned): Ceres evaluates the two at the same point one after
  // the other, and the kinematics poses its chain once for both (OsimChainKinematics::Update).
  JointCentreCost(MarkerKinematics* kinematics, const std::vector<int>& segments)
      : kinematics_(kinematics), segments_(segments), centres_(segments.size()), jacobians_(segments.size()),
        targets_(segments.size()), projection_(segments.size(), Eigen::Matrix3d::Zero()) {
    set_num_residuals(3 * static_cast<int>(segments_.size()));
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(kNumJoints);
  }
  void SetReference(const Rigid3d& world_from_pelvis_ref) { ref_ = world_from_pelvis_ref; }
  void SetTarget(int k, const JointCentreTarget& t) {
    targets_[k] = t;
    const double sw = std::sqrt(std::max(0.0, t.weight));
    projection_[k] = sw * (t.axis.squaredNorm() > 0 ? Eigen::Matrix3d(Eigen::Matrix3d::Identity() - t.axis * t.axis.transpose())
                                                    : Eigen::Matrix3d::Identity());
  }
  const std::vector<Eigen::Vector3d>& centres() const { return centres_; }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const bool want_jacobians = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
    Eigen::Matrix3d dr_map = Eigen::Matrix3d::Identity();
    const PoseParameters q = StoredParameters(ref_, parameters, want_jacobians ? &dr_map : nullptr);
    kinematics_->LinearizeJointCentres(q, segments_, centres_,
                                       want_jacobians ? std::span<PointPoseJacobian>(jacobians_) : std::span<PointPoseJacobian>());
    for (size_t k = 0; k < segments_.size(); ++k) {
      const Eigen::Matrix3d& P = projection_[k];
      Eigen::Map<Eigen::Vector3d>(residuals + 3 * k) = P * (centres_[k] - targets_[k].point);
      if (want_jacobians) WriteResidualJacobian(P, jacobians_[k], dr_map, static_cast<int>(k), jacobians);
    }
    return true;
  }

 private:
  MarkerKinematics* kinematics_;  // not owned
  std::vector<int> segments_;
  mutable std::vector<Eigen::Vector3d> centres_;
  mutable std::vector<PointPoseJacobian> jacobians_;
  std::vector<JointCentreTarget> targets_;
  std::vector<Eigen::Matrix3d> projection_;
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

// The functional joint targets of a trial (FunctionalJointTargetOptions): target segments, per frame
// one JointCentreTarget per segment, and a line per joint for the summary.
struct TrialJointTargets {
  std::vector<int> segments;
  std::vector<std::string> names;
  std::vector<std::vector<JointCentreTarget>> per_frame;  // [frame][target]
  std::vector<std::string> report;
};

// One joint's AddBiomechanics term (JointTargetEstimator::kSphereCylinder): the sphere fit of the
// markers on its parent and child segments and the cylinder fit, both from the first pass' joint
// centres, and the one term the losses choose (capture/joint_fit.h). A joint qualifies as in
// AddBiomechanics: markers on both segments, 3 in all. The cylinder starts on the first pass' joint
// rotation axes (`model_axes`).
void AddSphereCylinderTarget(const std::string& joint, int parent, int child, const std::vector<std::vector<int>>& cluster,
                             const MarkerRecording& recording, const FunctionalJointTargetOptions& options,
                             const std::function<std::vector<Eigen::Vector3d>(int)>& model_centres,
                             const std::function<std::vector<Eigen::Vector3d>(int)>& model_axes, TrialJointTargets* out) {
  if (parent < 0 || child < 0) return;
  const std::vector<int>& a = cluster[parent];
  const std::vector<int>& b = cluster[child];
  if (a.empty() || b.empty() || a.size() + b.size() < 3) {
    out->report.push_back(joint + ": none (" + CountOf(a.size(), "marker") + " on its parent, " +
                          CountOf(b.size(), "marker") + " on its child; 1 on each and 3 in all needed)");
    return;
  }
  std::vector<int> markers = a;
  markers.insert(markers.end(), b.begin(), b.end());
  const std::vector<Eigen::Vector3d> start = model_centres(child);
  std::ostringstream line;
  line << joint << " (" << CountOf(markers.size(), "marker") << "): ";
  try {
    const SphereFit sphere = FitJointCentreSphere(recording, markers, start, options.fit);
    line << sphere.BriefReport();
    double cylinder_loss = std::numeric_limits<double>::infinity();
    CylinderFit cylinder;
    try {
      cylinder = FitJointAxisCylinder(recording, markers, start, model_axes(child), sphere.centre_in_world, options.fit);
      cylinder_loss = cylinder.loss;
      line << "; " << cylinder.BriefReport();
    } catch (const InputError& e) {
      line << "; no cylinder (" << e.what() << ")";
    }
    const double variability = JointMarkerVariability(recording, markers);
    const JointFitWeights w = JointFitWeightsFromLosses(sphere.loss, cylinder_loss, variability, options.fit);
    std::ostringstream term;
    term.precision(3);
    term << "; variability " << variability << "; term: " << (w.cylinder > 0 ? "axis, weight " : "centre, weight ")
         << (w.cylinder > 0 ? w.cylinder : w.sphere);
    line << term.str();
    std::vector<JointCentreTarget> targets(recording.NumFrames());
    for (int f = 0; f < recording.NumFrames(); ++f) {
      // The residual is w (c_model - c), ours sqrt(weight) P (c_model - c): weight = w^2.
      if (w.cylinder > 0) {
        if (cylinder.point_in_world[f].allFinite()) {
          targets[f] = JointCentreTarget{cylinder.point_in_world[f], cylinder.axis_in_world[f], w.cylinder * w.cylinder};
        }
      } else if (sphere.centre_in_world[f].allFinite()) {
        targets[f] = JointCentreTarget{sphere.centre_in_world[f], Eigen::Vector3d::Zero(), w.sphere * w.sphere};
      }
    }
    out->segments.push_back(child);
    out->names.push_back(joint);
    out->per_frame.resize(recording.NumFrames());
    for (int f = 0; f < recording.NumFrames(); ++f) out->per_frame[f].push_back(targets[f]);
  } catch (const InputError& e) {
    line << "none (" << e.what() << ")";
  }
  out->report.push_back(line.str());
}

// The markers the sphere / cylinder fits see: as AddBiomechanics', every marker the model and the
// recording both have (the IK markers, and those the set leaves out of IK, e.g. a lab's hip centre
// marker that the model file places on the femur), static-only ones aside.
std::vector<IkMarker> JointFitMarkers(const LegModel& model, const MarkerSet& set, const MarkerRecording& recording,
                                      const std::vector<IkMarker>& ik_markers) {
  std::vector<IkMarker> out = ik_markers;
  const MarkerSetMatch match = MatchMarkerSet(set, recording, TrialKind::kDynamic);
  for (size_t i = 0; i < set.markers.size(); ++i) {
    const MarkerSetEntry& e = set.markers[i];
    if (e.UsedInIk() || e.static_only || match.recording_index[i] < 0) continue;
    const int model_marker = model.MarkerIndex(e.name);
    if (model_marker >= 0) out.push_back(IkMarker{e.name, model_marker, match.recording_index[i], 1.0});
  }
  return out;
}

// The first IK pass the joint terms are estimated from: the model, the recording, the pass and the
// kinematics it ran on.
struct FirstPass {
  const LegModel& model;
  const MarkerRecording& recording;
  const IkTrialResult& result;
  MarkerKinematics* kinematics;
};

// The model's joint centre of `segment` in every frame of the first pass (NaN where flagged).
std::vector<Eigen::Vector3d> FirstPassJointCentres(const FirstPass& pass, int segment) {
  const MarkerRecording& recording = pass.recording;
  std::vector<Eigen::Vector3d> c(recording.NumFrames(), Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  const int seg[1] = {segment};
  for (int f = 0; f < recording.NumFrames(); ++f) {
    if (pass.result.frames[f].flagged) continue;
    pass.kinematics->LinearizeJointCentres(pass.result.frames[f].pose.ToParameters(), seg, std::span<Eigen::Vector3d>(&c[f], 1), {});
  }
  return c;
}

// The rotation of `segment` by the joint above it at `pose`, and the frame its axis is in (world, or
// with `parent_coordinates` the parent body's coordinates read as OpenSim ground ones; see
// FirstPassJointAxes). `posed` and `rest` are scratch states of the model.
Eigen::AngleAxisd JointTurn(const FirstPass& pass, int segment, LegPose pose, bool parent_coordinates,
                            LegState* posed, LegState* rest, Eigen::Matrix3d* world_from_axis_coordinates) {
  const LegModel& model = pass.model;
  const int parent = model.segment_parent(segment);
  OsimChainKinematics* const chain = dynamic_cast<OsimChainKinematics*>(pass.kinematics);
  // The parent-coordinates axis as a direction in our world: OpenSim body coordinates are ground
  // coordinates to AddBiomechanics, world_from_ground turns them into ours; the leg model's
  // segment frames carry OpenSim's body axes already relabelled as ours (x, -z, y), so its
  // parent-segment coordinates are that direction as they are.
  *world_from_axis_coordinates = Eigen::Matrix3d::Identity();
  if (parent_coordinates && chain != nullptr) {
    const PoseParameters q = pose.ToParameters();
    *world_from_axis_coordinates = WorldFromFileAxes(UpAxis::kY);
    return Eigen::AngleAxisd(chain->WorldFromBody(q, parent).rotation.transpose() * chain->WorldFromBody(q, segment).rotation);
  }
  if (parent_coordinates) {
    UpdateKinematics(model, pose, posed);
    return Eigen::AngleAxisd(posed->world_from_segment(parent).rotation.transpose() * posed->world_from_segment(segment).rotation);
  }
  UpdateKinematics(model, pose, posed);
  for (int j = 0; j < kNumJoints; ++j) {
    if (model.joint_segment(j) == segment) pose.angles[j] = 0.0;
  }
  UpdateKinematics(model, pose, rest);
  return Eigen::AngleAxisd(posed->world_from_segment(segment).rotation * rest->world_from_segment(segment).rotation.transpose());
}

// The rotation axis of the joint above `segment` in every frame of the first pass, in the world: the
// axis of the rotation its own angles give the segment (the segment posed against the same pose with
// those angles at 0; on the leg model, whose rotations approximate an .osim chain's). Below 0.1 rad
// (AddBiomechanics' threshold) the previous frame's axis, and before the first such frame the
// first one's; signs kept continuous. NaN where flagged or where no frame has one.
// With CylinderStartAxis::kParentCoordinates, AddBiomechanics' direction instead: the axis of the
// child body's rotation relative to its parent body, its parent-body coordinates read as OpenSim
// ground coordinates (see the enum), OpenSim's x axis before the first usable frame.
std::vector<Eigen::Vector3d> FirstPassJointAxes(const FirstPass& pass, int segment, bool parent_coordinates) {
  const int num_frames = pass.recording.NumFrames();
  const Eigen::Matrix3d world_from_ground = WorldFromFileAxes(UpAxis::kY);
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<Eigen::Vector3d> axes(num_frames, nan);
  LegState posed(pass.model), rest(pass.model);
  Eigen::Vector3d previous = parent_coordinates ? Eigen::Vector3d(world_from_ground * Eigen::Vector3d::UnitX()) : nan;
  std::vector<int> waiting;  // frames before the first usable axis
  bool any_frame = false;
  for (int f = 0; f < num_frames; ++f) {
    if (pass.result.frames[f].flagged) continue;
    Eigen::Matrix3d world_from_axis_coordinates;
    const Eigen::AngleAxisd turn =
        JointTurn(pass, segment, pass.result.frames[f].pose, parent_coordinates, &posed, &rest, &world_from_axis_coordinates);
    Eigen::Vector3d axis = previous;
    if (turn.angle() >= 0.1) {
      axis = parent_coordinates ? Eigen::Vector3d(world_from_axis_coordinates * turn.axis()) : turn.axis();
      // (AddBiomechanics keeps the first frame's sign as it comes, x axis or not.)
      if (previous.allFinite() && (!parent_coordinates || any_frame) && axis.dot(previous) < 0) axis = -axis;
    }
    any_frame = true;
    if (!axis.allFinite()) {
      waiting.push_back(f);
      continue;
    }
    if (!previous.allFinite()) {
      for (int w : waiting) axes[w] = axis;
      waiting.clear();
    }
    axes[f] = previous = axis;
  }
  return axes;
}

// Clusters: the recording columns of the estimator's markers on each segment (the IK markers for
// ours, every marker the model and recording share for the sphere / cylinder fits), not those the
// extra coordinates move: the trunk is no part of the pelvis' rigid cluster and keeps no distance
// to the hip centre.
std::vector<std::vector<int>> EstimatorClusters(const LegModel& model, const std::vector<IkMarker>& markers,
                                                MarkerKinematics* kinematics) {
  std::vector<std::vector<int>> cluster(model.num_segments());
  for (const IkMarker& m : markers) {
    if (m.recording_marker < 0 || kinematics->MarkerMovesWithExtra(m.model_marker)) continue;
    cluster[model.marker_segment(m.model_marker)].push_back(m.recording_marker);
  }
  return cluster;
}

// Our functional term of `joint` (child segment `child`, between the clusters of `proximal` and
// `distal`): a hinge axis (`axis`) or a SCoRE centre with the first pass' centres as its prior, at
// `weight`; a line of the report either way.
void AddFunctionalTarget(const FirstPass& pass, const std::vector<std::vector<int>>& cluster,
                         const FunctionalJointTargetOptions& options, const std::string& joint, const std::string& child,
                         int proximal, int distal, double weight, bool axis, TrialJointTargets* out) {
  const LegModel& model = pass.model;
  const MarkerRecording& recording = pass.recording;
  if (!(weight > 0)) return;
  const int seg = model.SegmentIndex(child);
  if (seg <= 0 || proximal < 0 || distal < 0) {
    out->report.push_back(joint + ": none (the model has no segment " + child + ")");
    return;
  }
  if (cluster[proximal].size() < 3 || cluster[distal].size() < 3) {
    out->report.push_back(joint + ": none (" + model.segment_name(proximal) + " has " + CountOf(cluster[proximal].size(), "marker") +
                          ", " + model.segment_name(distal) + " " + CountOf(cluster[distal].size(), "marker") + "; 3 each needed)");
    return;
  }
  std::vector<JointCentreTarget> targets(recording.NumFrames());
  try {
    if (axis) {
      const FunctionalHingeAxis a = EstimateFunctionalHingeAxis(recording, cluster[proximal], cluster[distal],
                                                                options.min_knee_rotation_range, options.estimate);
      for (int f = 0; f < recording.NumFrames(); ++f) {
        if (!a.point_in_world[f].allFinite()) continue;
        targets[f] = JointCentreTarget{a.point_in_world[f], a.axis_in_world[f], weight};
      }
      std::ostringstream line;
      line.setf(std::ios::fixed);
      line.precision(1);
      line << joint << " axis: " << a.BriefReport() << ", axis point residual RMS " << 1000 * a.point_rms_residual << " mm";
      out->report.push_back(line.str());
    } else {
      FunctionalJointPrior prior;
      prior.centre_in_world = FirstPassJointCentres(pass, seg);
      prior.weight = options.prior_weight;
      const FunctionalJointCentre c =
          EstimateFunctionalJointCentre(recording, cluster[proximal], cluster[distal], options.estimate, &prior);
      for (int f = 0; f < recording.NumFrames(); ++f) {
        if (!c.centre_in_world[f].allFinite()) continue;
        targets[f] = JointCentreTarget{c.centre_in_world[f], Eigen::Vector3d::Zero(), weight};
      }
      out->report.push_back(joint + " centre: " + c.BriefReport());
    }
  } catch (const InputError& e) {
    out->report.push_back(joint + ": none (" + e.what() + ")");
    return;
  }
  out->segments.push_back(seg);
  out->names.push_back(joint);
  for (int f = 0; f < recording.NumFrames(); ++f) {
    if (out->per_frame.size() < static_cast<size_t>(recording.NumFrames())) out->per_frame.resize(recording.NumFrames());
    out->per_frame[f].push_back(targets[f]);
  }
}

TrialJointTargets EstimateTrialJointTargets(const LegModel& model, const std::vector<IkMarker>& markers,
                                            const std::vector<IkMarker>& joint_fit_markers,
                                            const MarkerRecording& recording, const FunctionalJointTargetOptions& options,
                                            const IkTrialResult& first_pass, MarkerKinematics* kinematics) {
  TrialJointTargets out;
  const FirstPass pass{model, recording, first_pass, kinematics};
  const bool sphere_cylinder = options.estimator == JointTargetEstimator::kSphereCylinder;
  const std::vector<std::vector<int>> cluster =
      EstimatorClusters(model, sphere_cylinder ? joint_fit_markers : markers, kinematics);
  const int pelvis = 0;
  if (sphere_cylinder) {
    const bool parent_coordinates = options.cylinder_start == CylinderStartAxis::kParentCoordinates;
    const auto model_centres = [&](int segment) { return FirstPassJointCentres(pass, segment); };
    const auto model_axes = [&](int segment) { return FirstPassJointAxes(pass, segment, parent_coordinates); };
    for (const char* side : {"_r", "_l"}) {
      const std::string s(side);
      const int thigh = model.SegmentIndex("thigh" + s), shank = model.SegmentIndex("shank" + s);
      const int talus = model.SegmentIndex("talus" + s), foot = model.SegmentIndex("foot" + s);
      AddSphereCylinderTarget("hip" + s, pelvis, thigh, cluster, recording, options, model_centres, model_axes, &out);
      AddSphereCylinderTarget("knee" + s, thigh, shank, cluster, recording, options, model_centres, model_axes, &out);
      AddSphereCylinderTarget("ankle" + s, shank, talus, cluster, recording, options, model_centres, model_axes, &out);
      AddSphereCylinderTarget("subtalar" + s, talus, foot, cluster, recording, options, model_centres, model_axes, &out);
    }
    return out;
  }
  for (const char* side : {"_r", "_l"}) {
    const std::string s(side);
    const int thigh = model.SegmentIndex("thigh" + s), shank = model.SegmentIndex("shank" + s), foot = model.SegmentIndex("foot" + s);
    AddFunctionalTarget(pass, cluster, options, "hip" + s, "thigh" + s, pelvis, thigh, options.hip_centre_weight, false, &out);
    AddFunctionalTarget(pass, cluster, options, "knee" + s, "shank" + s, thigh, shank, options.knee_axis_weight, true, &out);
    AddFunctionalTarget(pass, cluster, options, "ankle" + s, "talus" + s, shank, foot, options.ankle_centre_weight, false, &out);
  }
  return out;
}

// Why the solver gave no usable pose, in one line of our own: Ceres' message runs over several lines
// and names parameter blocks by their address.
std::string SolverFailureReason(const ceres::Solver::Summary& summary) {
  const std::string& m = summary.message;
  if (m.find("bound") != std::string::npos || m.find("feasib") != std::string::npos) {
    return "a joint's limits leave no room for a pose (a lower bound not below its upper bound, or the start "
           "outside them)";
  }
  if (m.find("valuation") != std::string::npos || m.find("finite") != std::string::npos ||
      m.find("NaN") != std::string::npos || m.find("invalid step") != std::string::npos) {
    return "the marker cost could not be evaluated (a non-finite value)";
  }
  const int iterations = std::max(0, static_cast<int>(summary.iterations.size()) - 1);
  return "no usable pose after " + CountOf(iterations, "iteration") + " (" +
         Lower(ceres::TerminationTypeToString(summary.termination_type)) + ")";
}

}  // namespace

struct InverseKinematics::Impl {
  const LegModel& model;
  std::vector<IkMarker> markers;
  InverseKinematicsOptions options;
  MarkerCost* cost = nullptr;  // owned by problem
  JointCentreCost* centre_cost = nullptr;  // owned by problem; null without target segments
  std::vector<int> target_segments;
  std::vector<bool> excluded;  // per IK marker: seen, not fitted
  // Per IK marker its row in `cost` (fitted) or in `excluded_ids` (excluded): the excluded markers
  // are posed once after the solve instead of adding zero rows to every evaluation.
  std::vector<int> cost_row;
  std::vector<int> excluded_ids;  // model markers, posed by the marker cost's kinematics
  std::vector<Eigen::Vector3d> excluded_points;
  std::unique_ptr<ceres::Problem> problem;
  double root[6] = {0, 0, 0, 0, 0, 0};
  double angles[kNumJoints] = {};
  std::vector<double> extra;  // the extra coordinates' block (sized once: Ceres keeps its address)
  std::vector<JointLimit> extra_limits;
  ceres::Solver::Options solver_options;
  ceres::Solver::Summary solver_summary;
  // Per segment: index for counting, how many IK markers the set puts there, and the requirement.
  std::vector<int> marker_count_segment;
  std::vector<int> defined_per_segment, required_per_segment, valid_per_segment;
  std::vector<bool> locked;        // held constant: locked_joints or locked by the model
  std::vector<bool> model_locked;  // locked by the model (equal limits): held at that value
  std::vector<double> residuals;  // 3 x markers, for the final evaluation
  std::vector<double> centre_residuals;  // 3 x target segments, for the final evaluation

  Impl(const LegModel& m, std::vector<IkMarker> mk, const InverseKinematicsOptions& o)
      : model(m), markers(std::move(mk)), options(o) {}

  // The fitted markers' model ids (the excluded ones' into excluded_ids), each marker's row.
  std::vector<int> SplitExcludedMarkers();
  // The Ceres problem: the marker cost (with the extra coordinates' block and bounds), the pelvis
  // held, the joint centre terms of `segments`.
  void BuildProblem(const std::vector<int>& ids, const MarkerKinematics* kinematics, std::vector<int> segments);
  // Held joints: those named in locked_joints, and those the model locks (a limit with equal bounds,
  // e.g. a coordinate locked in an .osim), held at that value; the others' bounds.
  void HoldLockedJoints();
  // The solver's settings from the options.
  void SetSolverOptions();
  // Per IK marker the segment it counts for, and per segment how many are defined and required.
  void CountMarkersPerSegment(const MarkerKinematics* kinematics);

  // A frame's measurements into the marker cost (gaps at weight 0) and its joint centre targets;
  // the valid markers per segment. Returns the number of valid markers.
  int SetMeasurements(std::span<const Eigen::Vector3d> measured, const LegPose& initial,
                      std::span<const JointCentreTarget> targets);
  // Whether a segment has fewer valid markers than it needs.
  bool SomeSegmentShort() const;
  // The start: the pelvis reference, the angles (clamped, the model's locked joints at their value)
  // and the extra coordinates.
  void SetStart(const LegPose& initial, std::span<const double> initial_extra);
  // Ceres on the problem with 3 valid markers or more: iterations, convergence, a solver cause.
  void Solve(int num_valid, IkFrameResult* result);
  // The markers at the solution: the fitted ones in the cost, the excluded ones posed.
  void PoseMarkersAtSolution();
  // The fitted markers' (k = 0) and the excluded ones' (k = 1) errors against `measured`, apart.
  void MarkerErrors(std::span<const Eigen::Vector3d> measured, IkFrameResult* result) const;
};

int InverseKinematics::Impl::SetMeasurements(std::span<const Eigen::Vector3d> measured, const LegPose& initial,
                                             std::span<const JointCentreTarget> targets) {
  const int n = static_cast<int>(markers.size());
  LEGTRACK_CHECK(static_cast<int>(measured.size()) == n);
  LEGTRACK_CHECK(targets.empty() || targets.size() == target_segments.size())
      << targets.size() << " joint targets for " << target_segments.size() << " target segments";
  if (centre_cost != nullptr) {
    for (size_t k = 0; k < target_segments.size(); ++k) {
      centre_cost->SetTarget(static_cast<int>(k), targets.empty() ? JointCentreTarget{} : targets[k]);
    }
    centre_cost->SetReference(initial.world_from_pelvis);
  }
  std::fill(valid_per_segment.begin(), valid_per_segment.end(), 0);
  int num_valid = 0;
  for (int i = 0; i < n; ++i) {
    const bool valid = measured[i].allFinite();
    if (!excluded[i]) {
      cost->SetMeasured(cost_row[i], valid ? measured[i] : Eigen::Vector3d::Zero(), valid ? std::sqrt(markers[i].weight) : 0.0);
    }
    if (valid) {
      ++num_valid;
      if (marker_count_segment[i] >= 0) ++valid_per_segment[marker_count_segment[i]];
    }
  }
  return num_valid;
}

bool InverseKinematics::Impl::SomeSegmentShort() const {
  for (int s = 0; s < model.num_segments(); ++s) {
    if (valid_per_segment[s] < required_per_segment[s]) return true;
  }
  return false;
}

void InverseKinematics::Impl::SetStart(const LegPose& initial, std::span<const double> initial_extra) {
  cost->SetReference(initial.world_from_pelvis);
  std::fill(root, root + 6, 0.0);
  const JointAngles start = options.use_joint_limits ? model.ClampToLimits(initial.angles) : initial.angles;
  for (int j = 0; j < kNumJoints; ++j) angles[j] = model_locked[j] ? model.joint_limits()[j].lower : start[j];
  LEGTRACK_CHECK(initial_extra.empty() || initial_extra.size() == extra.size())
      << initial_extra.size() << " extra coordinates for " << extra.size();
  for (size_t e = 0; e < extra.size(); ++e) {
    const double v = initial_extra.empty() ? 0.0 : initial_extra[e];
    extra[e] = options.use_joint_limits ? std::clamp(v, extra_limits[e].lower, extra_limits[e].upper) : v;
  }
}

void InverseKinematics::Impl::Solve(int num_valid, IkFrameResult* result) {
  if (num_valid < 3) {
    result->iterations = 0;
    result->converged = false;
    return;
  }
  ceres::Solve(solver_options, problem.get(), &solver_summary);
  result->iterations = static_cast<int>(solver_summary.iterations.size()) - 1;
  result->converged = solver_summary.termination_type == ceres::CONVERGENCE;
  if (!solver_summary.IsSolutionUsable()) {
    IkFlagCause cause;
    cause.kind = IkFlagCause::Kind::kSolver;
    cause.solver_message = SolverFailureReason(solver_summary);
    result->flag_causes.push_back(cause);
  }
}

void InverseKinematics::Impl::PoseMarkersAtSolution() {
  // Marker positions at the solution (one more evaluation; cheap next to the solve).
  const double* params[3] = {root, angles, extra.data()};
  cost->Evaluate(params, residuals.data(), nullptr);
  if (centre_cost != nullptr) {
    centre_residuals.resize(3 * target_segments.size());
    centre_cost->Evaluate(params, centre_residuals.data(), nullptr);
  }
  if (!excluded_ids.empty()) {
    // The marker cost's kinematics was just posed at this point (the chain poses itself once).
    MarkerKinematics& k = *cost->kinematics();
    const PoseParameters q = StoredParameters(cost->reference(), params, nullptr);
    if (extra.empty()) {
      k.LinearizeMarkers(q, excluded_ids, excluded_points, {});
    } else {
      k.LinearizeMarkersWithExtra(q, extra, excluded_ids, excluded_points, {}, {});
    }
  }
}

void InverseKinematics::Impl::MarkerErrors(std::span<const Eigen::Vector3d> measured, IkFrameResult* result) const {
  const int n = static_cast<int>(markers.size());
  result->marker_errors.resize(n);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double sum_sq[2] = {0, 0}, max_error[2] = {0, 0};
  int max_marker[2] = {-1, -1}, count[2] = {0, 0};
  for (int i = 0; i < n; ++i) {
    if (!measured[i].allFinite()) {
      result->marker_errors[i] = kNaN;
      continue;
    }
    const Eigen::Vector3d& posed = excluded[i] ? excluded_points[cost_row[i]] : cost->points()[cost_row[i]];
    const double e = (posed - measured[i]).norm();
    result->marker_errors[i] = e;
    const int k = excluded[i] ? 1 : 0;
    sum_sq[k] += e * e;
    ++count[k];
    if (e > max_error[k]) {
      max_error[k] = e;
      max_marker[k] = i;
    }
  }
  result->num_markers = count[0];
  result->rms_error = count[0] ? std::sqrt(sum_sq[0] / count[0]) : kNaN;
  result->max_error = max_error[0];
  result->max_error_marker = max_marker[0];
  result->num_excluded_markers = count[1];
  result->excluded_rms_error = count[1] ? std::sqrt(sum_sq[1] / count[1]) : kNaN;
  result->excluded_max_error = count[1] ? max_error[1] : kNaN;
  result->excluded_max_error_marker = max_marker[1];
}

std::vector<int> InverseKinematics::Impl::SplitExcludedMarkers() {
  excluded.assign(markers.size(), false);
  for (size_t i = 0; i < markers.size(); ++i) {
    for (const std::string& name : options.excluded_markers) {
      if (markers[i].name == name) excluded[i] = true;
    }
  }
  std::vector<int> ids;
  for (size_t i = 0; i < markers.size(); ++i) {
    const IkMarker& m = markers[i];
    LEGTRACK_CHECK(m.model_marker >= 0 && m.model_marker < model.num_markers()) << "IK marker " << m.name;
    LEGTRACK_CHECK(m.weight > 0) << "IK marker " << m.name;
    std::vector<int>& list = excluded[i] ? excluded_ids : ids;
    cost_row.push_back(static_cast<int>(list.size()));
    list.push_back(m.model_marker);
  }
  LEGTRACK_CHECK(!ids.empty()) << "every IK marker is excluded from the fit";
  return ids;
}

void InverseKinematics::Impl::BuildProblem(const std::vector<int>& ids, const MarkerKinematics* kinematics,
                                           std::vector<int> segments) {
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem = std::make_unique<ceres::Problem>(problem_options);
  if (kinematics != nullptr) {
    LEGTRACK_CHECK(kinematics->num_markers() == model.num_markers())
        << kinematics->Describe() << " has " << kinematics->num_markers() << " markers, the model " << model.num_markers();
  }
  cost = new MarkerCost(kinematics ? kinematics->Clone() : std::make_unique<LegModelMarkerKinematics>(model), ids);
  if (cost->num_extra() > 0) {
    const MarkerKinematics& k = *kinematics;  // only an explicit kinematics has extra coordinates
    extra.assign(cost->num_extra(), 0.0);
    extra_limits = k.extra_coordinate_limits();
    LEGTRACK_CHECK(extra_limits.size() == extra.size());
    problem->AddResidualBlock(cost, nullptr, root, angles, extra.data());
    if (options.use_joint_limits) {
      for (size_t e = 0; e < extra.size(); ++e) {
        problem->SetParameterLowerBound(extra.data(), static_cast<int>(e), extra_limits[e].lower);
        problem->SetParameterUpperBound(extra.data(), static_cast<int>(e), extra_limits[e].upper);
      }
    }
  } else {
    problem->AddResidualBlock(cost, nullptr, root, angles);
  }
  if (options.lock_pelvis) problem->SetParameterBlockConstant(root);
  target_segments = std::move(segments);
  if (!target_segments.empty()) {
    for (int seg : target_segments) LEGTRACK_CHECK(seg > 0 && seg < model.num_segments()) << "target segment " << seg;
    centre_cost = new JointCentreCost(cost->kinematics(), target_segments);
    problem->AddResidualBlock(centre_cost, nullptr, root, angles);
  }
  excluded_points.resize(excluded_ids.size());
}

// A held joint gets no bounds: Ceres takes equal bounds as an infeasible problem.
void InverseKinematics::Impl::HoldLockedJoints() {
  locked.assign(kNumJoints, false);
  model_locked.assign(kNumJoints, false);
  for (const std::string& name : options.locked_joints) locked[JointIndexFromName(name)] = true;
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& limit = model.joint_limits()[j];
    LEGTRACK_CHECK(limit.lower <= limit.upper)
        << model.name() << ": " << kJointNames[j] << " limits [" << limit.lower << ", " << limit.upper << "]";
    if (limit.lower == limit.upper) locked[j] = model_locked[j] = true;
  }
  std::vector<int> locked_indices;
  for (int j = 0; j < kNumJoints; ++j) {
    if (locked[j]) locked_indices.push_back(j);
  }
  if (static_cast<int>(locked_indices.size()) == kNumJoints) {
    problem->SetParameterBlockConstant(angles);
  } else if (!locked_indices.empty()) {
    problem->SetManifold(angles, new ceres::SubsetManifold(kNumJoints, locked_indices));
  }
  if (options.use_joint_limits) {
    for (int j = 0; j < kNumJoints; ++j) {
      if (locked[j]) continue;
      problem->SetParameterLowerBound(angles, j, model.joint_limits()[j].lower);
      problem->SetParameterUpperBound(angles, j, model.joint_limits()[j].upper);
    }
  }
}

void InverseKinematics::Impl::SetSolverOptions() {
  ceres::Solver::Options& so = solver_options;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // The normal equations by dense Cholesky (the ~24-27 parameters against 3 rows per marker): in
  // one run over the AddBiomechanics subject 4 trials about a fifth less CPU time than dense QR
  // with the same iterations per frame and poses equal to 3e-12 (rad, m); the systems are far
  // from singular (the damping keeps them definite).
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
}

void InverseKinematics::Impl::CountMarkersPerSegment(const MarkerKinematics* kinematics) {
  marker_count_segment.resize(markers.size());
  defined_per_segment.assign(model.num_segments(), 0);
  for (size_t i = 0; i < markers.size(); ++i) {
    // A marker moved by the kinematics' extra coordinates (trunk, arms) counts for no segment.
    if (kinematics != nullptr && kinematics->MarkerMovesWithExtra(markers[i].model_marker)) {
      marker_count_segment[i] = -1;
      continue;
    }
    marker_count_segment[i] = CountingSegment(model, model.marker_segment(markers[i].model_marker));
    ++defined_per_segment[marker_count_segment[i]];
  }
  required_per_segment.assign(model.num_segments(), 0);
  for (int s = 0; s < model.num_segments(); ++s) {
    const int want = s == 0 ? options.min_markers_pelvis : options.min_markers_per_segment;
    required_per_segment[s] = std::min(want, defined_per_segment[s]);
  }
  valid_per_segment.assign(model.num_segments(), 0);
}

InverseKinematics::InverseKinematics(const LegModel& model, std::vector<IkMarker> markers,
                                     const InverseKinematicsOptions& options, const MarkerKinematics* kinematics,
                                     std::vector<int> target_segments)
    : impl_(std::make_unique<Impl>(model, std::move(markers), options)) {
  options.Validate();
  Impl& d = *impl_;
  const std::vector<int> ids = d.SplitExcludedMarkers();
  d.BuildProblem(ids, kinematics, std::move(target_segments));
  d.HoldLockedJoints();
  d.SetSolverOptions();
  d.CountMarkersPerSegment(kinematics);
  d.residuals.resize(3 * ids.size());
}

InverseKinematics::~InverseKinematics() = default;

const std::vector<IkMarker>& InverseKinematics::markers() const { return impl_->markers; }

const std::vector<Eigen::Vector3d>& InverseKinematics::joint_centres() const {
  static const std::vector<Eigen::Vector3d> kNone;
  return impl_->centre_cost ? impl_->centre_cost->centres() : kNone;
}

int InverseKinematics::num_extra_coordinates() const { return static_cast<int>(impl_->extra.size()); }

std::vector<IkFlagCause> InverseKinematics::MarkerShortfalls(std::span<const Eigen::Vector3d> measured) const {
  const Impl& d = *impl_;
  LEGTRACK_CHECK(measured.size() == d.markers.size());
  std::vector<IkFlagCause> causes;
  if (std::none_of(measured.begin(), measured.end(), [](const Eigen::Vector3d& p) { return p.allFinite(); })) {
    IkFlagCause none;
    none.kind = IkFlagCause::Kind::kNoMarkers;
    causes.push_back(none);
    return causes;
  }
  std::vector<int> valid(d.model.num_segments(), 0);
  for (size_t i = 0; i < d.markers.size(); ++i) {
    if (d.marker_count_segment[i] >= 0 && measured[i].allFinite()) ++valid[d.marker_count_segment[i]];
  }
  for (int s = 0; s < d.model.num_segments(); ++s) {
    if (valid[s] >= d.required_per_segment[s]) continue;
    IkFlagCause cause;
    cause.kind = IkFlagCause::Kind::kSegmentMarkers;
    cause.segment = d.model.segment_name(s);
    cause.num_seen = valid[s];
    cause.num_needed = d.required_per_segment[s];
    for (size_t i = 0; i < d.markers.size(); ++i) {
      if (d.marker_count_segment[i] == s && !measured[i].allFinite()) cause.missing.push_back(d.markers[i].name);
    }
    causes.push_back(std::move(cause));
  }
  return causes;
}

void InverseKinematics::SolveFrame(std::span<const Eigen::Vector3d> measured, const LegPose& initial,
                                   IkFrameResult* result, std::span<const JointCentreTarget> targets,
                                   std::span<const double> initial_extra) {
  Impl& d = *impl_;
  const int num_valid = d.SetMeasurements(measured, initial, targets);
  result->flag_causes.clear();
  if (d.SomeSegmentShort()) result->flag_causes = MarkerShortfalls(measured);  // allocates: a flagged frame only
  d.SetStart(initial, initial_extra);
  d.Solve(num_valid, result);
  result->flagged = !result->flag_causes.empty();
  result->pose = d.cost->PoseOf(d.root, d.angles);
  result->extra_coordinates = d.extra;
  d.PoseMarkersAtSolution();
  d.MarkerErrors(measured, result);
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

namespace {

// The frames of a trial in order with the warm start (see SolveTrial), into `result` (its marker
// names, times and summary.trial already set). `targets`: the joint targets (empty: none).
// Relative cost change and step at which the first pass of SolveTrial with joint targets stops.
constexpr double kFirstPassFunctionTolerance = 1e-4;

// The IK markers' positions in frame f of `recording` (NaN for a marker it lacks).
void FrameMarkers(const MarkerRecording& recording, const std::vector<IkMarker>& markers, int f,
                  std::vector<Eigen::Vector3d>* measured) {
  for (size_t i = 0; i < markers.size(); ++i) {
    (*measured)[i] = markers[i].recording_marker >= 0 ? recording.Position(f, markers[i].recording_marker)
                                                      : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
}

// The pelvis markers proper: those the extra coordinates move (the trunk's) left out.
std::vector<Eigen::Vector3d> PelvisMeasured(const std::vector<IkMarker>& markers, const MarkerKinematics* kinematics,
                                            const std::vector<Eigen::Vector3d>& measured) {
  std::vector<Eigen::Vector3d> pelvis_measured = measured;
  for (size_t i = 0; i < markers.size(); ++i) {
    if (kinematics != nullptr && kinematics->MarkerMovesWithExtra(markers[i].model_marker)) {
      pelvis_measured[i] = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  return pelvis_measured;
}

// A frame flagged for want of a start (InitialPoseFromPelvis failed): the gap flags as SolveFrame
// would set them, and the start itself unless the pelvis is short already.
void FlagFrameWithoutStart(const LegModel& model, const std::vector<IkMarker>& markers, const MarkerKinematics* kinematics,
                           const InverseKinematics& ik, const std::vector<Eigen::Vector3d>& measured,
                           const std::vector<Eigen::Vector3d>& pelvis_measured, IkFrameResult* r) {
  r->flagged = true;
  r->flag_causes = ik.MarkerShortfalls(measured);
  if (!r->LacksPelvis(model.segment_name(0))) {
    IkFlagCause start;
    start.kind = IkFlagCause::Kind::kPelvisStart;
    start.segment = model.segment_name(0);
    start.num_needed = 3;
    for (size_t i = 0; i < markers.size(); ++i) {
      if (model.marker_segment(markers[i].model_marker) != 0) continue;
      if (kinematics != nullptr && kinematics->MarkerMovesWithExtra(markers[i].model_marker)) continue;
      if (pelvis_measured[i].allFinite()) {
        ++start.num_seen;
      } else {
        start.missing.push_back(markers[i].name);
      }
    }
    r->flag_causes.insert(r->flag_causes.begin(), std::move(start));
  }
  r->marker_errors.assign(markers.size(), std::numeric_limits<double>::quiet_NaN());
  r->rms_error = r->max_error = std::numeric_limits<double>::quiet_NaN();
}

// What SolveFramesInOrder sums over the unflagged frames for the trial's summary.
struct TrialSums {
  double rms = 0, iterations = 0, excluded_rms = 0;
  int unflagged = 0, excluded_frames = 0;
  std::vector<double> target_sum_sq;  // per joint target: squared distance of the model's centre (or axis)
  std::vector<int> target_count;
};

// The distance of the model's joint centres from this frame's targets (for an axis target, from its line).
void AddJointTargetDistances(const InverseKinematics& ik, std::span<const JointCentreTarget> frame_targets, TrialSums* sums) {
  for (size_t k = 0; k < frame_targets.size(); ++k) {
    if (!(frame_targets[k].weight > 0)) continue;
    Eigen::Vector3d d = ik.joint_centres()[k] - frame_targets[k].point;
    if (frame_targets[k].axis.squaredNorm() > 0) d -= d.dot(frame_targets[k].axis) * frame_targets[k].axis;
    sums->target_sum_sq[k] += d.squaredNorm();
    ++sums->target_count[k];
  }
}

// An unflagged frame's marker errors into the sums and the summary's maxima (at time t).
void AddSolvedFrame(const IkFrameResult& r, const std::vector<IkMarker>& markers, double t, TrialSums* sums, IkSummary* s) {
  ++sums->unflagged;
  sums->rms += r.rms_error;
  s->max_rms_error = std::max(s->max_rms_error, r.rms_error);
  if (r.max_error > s->max_error) {
    s->max_error = r.max_error;
    s->max_error_marker = markers[r.max_error_marker].name + " @ t=" + FormatDouble(t);
  }
  if (r.num_excluded_markers > 0) {
    sums->excluded_rms += r.excluded_rms_error;
    ++sums->excluded_frames;
    if (r.excluded_max_error > s->excluded_max_error) {
      s->excluded_max_error = r.excluded_max_error;
      s->excluded_max_error_marker = markers[r.excluded_max_error_marker].name + " @ t=" + FormatDouble(t);
    }
  }
}

// The trial's means and the joint targets' RMS distances into the summary.
void FinishTrialSummary(const TrialSums& sums, int num_frames, const TrialJointTargets& targets, IkSummary* s) {
  s->excluded_mean_rms_error = sums.excluded_frames ? sums.excluded_rms / sums.excluded_frames : 0.0;
  s->num_frames = num_frames;
  s->mean_rms_error = sums.unflagged ? sums.rms / sums.unflagged : 0.0;
  s->mean_iterations = s->num_frames ? sums.iterations / s->num_frames : 0.0;
  s->joint_target_names = targets.names;
  s->joint_target_rms.clear();
  for (size_t k = 0; k < sums.target_sum_sq.size(); ++k) {
    s->joint_target_rms.push_back(sums.target_count[k] ? std::sqrt(sums.target_sum_sq[k] / sums.target_count[k]) : 0.0);
  }
}

void SolveFramesInOrder(const LegModel& model, const std::vector<IkMarker>& markers, const MarkerRecording& filtered,
                        const InverseKinematicsOptions& options, const MarkerKinematics* kinematics,
                        const TrialJointTargets& targets, const std::vector<std::vector<int>>& rejected_in_frame,
                        IkTrialResult* result, const IkTrialResult* start = nullptr) {
  InverseKinematics ik(model, markers, options, kinematics, targets.segments);
  TrialSums sums;
  sums.target_sum_sq.assign(targets.segments.size(), 0.0);
  sums.target_count.assign(targets.segments.size(), 0);
  std::vector<Eigen::Vector3d> measured(markers.size());
  result->frames.assign(filtered.NumFrames(), IkFrameResult{});
  LegPose warm;
  std::vector<double> warm_extra(ik.num_extra_coordinates(), 0.0);
  bool have_warm = false;
  const auto t0 = std::chrono::steady_clock::now();
  IkSummary& s = result->summary;
  for (int f = 0; f < filtered.NumFrames(); ++f) {
    FrameMarkers(filtered, markers, f, &measured);
    IkFrameResult& r = result->frames[f];
    if (!have_warm) {
      std::fill(warm_extra.begin(), warm_extra.end(), 0.0);
      const std::vector<Eigen::Vector3d> pelvis_measured = PelvisMeasured(markers, kinematics, measured);
      if (!InitialPoseFromPelvis(model, markers, pelvis_measured, &warm)) {
        FlagFrameWithoutStart(model, markers, kinematics, ik, measured, pelvis_measured, &r);
        r.rejected_markers = rejected_in_frame[f];
        s.num_rejected_samples += static_cast<int>(r.rejected_markers.size());
        ++s.num_flagged;
        continue;
      }
    }
    const std::span<const JointCentreTarget> frame_targets =
        targets.segments.empty() ? std::span<const JointCentreTarget>() : std::span<const JointCentreTarget>(targets.per_frame[f]);
    // A first pass's unflagged pose is a closer start than the last frame's.
    const bool from_start = start != nullptr && !start->frames[f].flagged;
    const bool extra_from_start = from_start && start->frames[f].extra_coordinates.size() == warm_extra.size();
    ik.SolveFrame(measured, from_start ? start->frames[f].pose : warm, &r, frame_targets,
                  extra_from_start ? start->frames[f].extra_coordinates : warm_extra);
    r.rejected_markers = rejected_in_frame[f];
    s.num_rejected_samples += static_cast<int>(r.rejected_markers.size());
    sums.iterations += r.iterations;
    if (!r.converged) ++s.num_not_converged;
    if (r.flagged) {
      ++s.num_flagged;
      // A frame without the pelvis restarts from the pelvis markers; otherwise keep the last good pose.
      if (r.LacksPelvis(model.segment_name(0))) have_warm = false;
      continue;
    }
    AddJointTargetDistances(ik, frame_targets, &sums);
    warm = r.pose;
    warm_extra = r.extra_coordinates;
    have_warm = true;
    AddSolvedFrame(r, markers, result->times[f], &sums, &s);
  }
  s.solve_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  FinishTrialSummary(sums, filtered.NumFrames(), targets, &s);
}

}  // namespace

namespace {

// `start_poses` (one per frame of `num_frames`) as a pass' result.
IkTrialResult GivenStart(const std::vector<LegPose>& start_poses, int num_frames) {
  IkTrialResult given_start;
  LEGTRACK_CHECK(static_cast<int>(start_poses.size()) == num_frames)
      << start_poses.size() << " start poses for " << num_frames << " frames";
  given_start.frames.resize(start_poses.size());
  for (size_t f = 0; f < start_poses.size(); ++f) given_start.frames[f].pose = start_poses[f];
  return given_start;
}

// A trial's result before any frame is solved: the markers (those the recording lacks too, so that
// outputs have fixed columns), which are excluded, their valid spans in `filtered`, the times.
IkTrialResult UnsolvedTrial(const std::vector<IkMarker>& markers, const MarkerRecording& recording,
                            const MarkerRecording& filtered, const InverseKinematicsOptions& options,
                            const MarkerKinematics* kinematics) {
  IkTrialResult result;
  for (const IkMarker& m : markers) {
    result.marker_names.push_back(m.name);
    const auto& excluded = options.excluded_markers;
    result.marker_excluded.push_back(std::find(excluded.begin(), excluded.end(), m.name) != excluded.end());
    result.summary.num_excluded_markers += result.marker_excluded.back() ? 1 : 0;
  }
  if (kinematics != nullptr) result.extra_coordinate_names = kinematics->extra_coordinate_names();
  result.times = filtered.times();
  result.summary.trial = recording.source().filename().string();
  for (const IkMarker& m : markers) {
    std::pair<int, int> span{-1, -1};
    for (int f = 0; m.recording_marker >= 0 && f < filtered.NumFrames(); ++f) {
      if (!filtered.IsValid(f, m.recording_marker)) continue;
      if (span.first < 0) span.first = f;
      span.second = f;
    }
    result.marker_valid_span.push_back(span);
  }
  return result;
}

// Some IK marker, and 3 pelvis markers in both the model and the recording: every frame starts from
// the pelvis markers (InitialPoseFromPelvis needs 3); with fewer, e.g. a model of another marker set,
// every frame would be flagged.
void CheckMarkersForIk(const LegModel& model, const MarkerSet& set, const MarkerRecording& recording,
                       const std::vector<IkMarker>& markers, const MarkerKinematics* kinematics) {
  if (markers.empty()) {
    ThrowInputError(recording.source().string(), "no marker of set '" + set.name + "' is both in the model and usable in IK");
  }
  std::vector<std::string> pelvis_markers;
  for (const IkMarker& m : markers) {
    if (m.recording_marker < 0 || model.marker_segment(m.model_marker) != 0) continue;
    if (kinematics != nullptr && kinematics->MarkerMovesWithExtra(m.model_marker)) continue;
    pelvis_markers.push_back(m.name);
  }
  if (pelvis_markers.size() < 3) {
    ThrowInputError(recording.source().string(),
                    "the model and the recording share fewer than 3 of the pelvis markers of set '" + set.name +
                        "' (shared: " + (pelvis_markers.empty() ? std::string("none") : Join(pelvis_markers)) +
                        "); IK needs 3 to place the pelvis, so no frame could be solved",
                    "Give a model (--model) whose markers carry this recording's marker names, or scale one from the "
                    "subject's static trial (--static) instead");
  }
}

// Per frame the IK markers (indices into `markers`) whose samples the gap-edge test rejected.
std::vector<std::vector<int>> RejectedInFrame(const GapOutlierResult& outliers, const std::vector<IkMarker>& markers,
                                              int num_frames) {
  std::vector<std::vector<int>> rejected_in_frame(num_frames);
  for (const RejectedSample& r : outliers.rejected) {
    for (size_t i = 0; i < markers.size(); ++i) {
      if (markers[i].recording_marker == r.marker) rejected_in_frame[r.frame].push_back(static_cast<int>(i));
    }
  }
  return rejected_in_frame;
}

}  // namespace

IkTrialResult SolveTrial(const LegModel& model, const MarkerSet& set, const MarkerRecording& recording,
                         const InverseKinematicsOptions& options, const MarkerKinematics* kinematics,
                         const std::vector<LegPose>* start_poses) {
  options.Validate();
  const IkTrialResult given_start = start_poses != nullptr ? GivenStart(*start_poses, recording.NumFrames()) : IkTrialResult{};
  const IkTrialResult* start = start_poses != nullptr ? &given_start : nullptr;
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
  IkTrialResult result = UnsolvedTrial(markers, recording, filtered, options, kinematics);
  CheckMarkersForIk(model, set, recording, markers, kinematics);
  const std::vector<std::vector<int>> rejected_in_frame = RejectedInFrame(outliers, markers, filtered.NumFrames());
  if (!options.joint_targets.enabled) {
    SolveFramesInOrder(model, markers, filtered, options, kinematics, {}, rejected_in_frame, &result, start);
    return result;
  }
  // With joint targets: a first pass without them gives the model's joint centres, the priors of the
  // centre estimates (FunctionalJointPrior); the second pass fits with the targets.
  // The first pass only places the model's joint centres for the priors (a prior's weight is small,
  // FunctionalJointTargetOptions::prior_weight): a coarser stop than the final fit's serves.
  IkTrialResult first = result;
  InverseKinematicsOptions first_options = options;
  first_options.function_tolerance = std::max(options.function_tolerance, kFirstPassFunctionTolerance);
  first_options.parameter_tolerance = std::max(options.parameter_tolerance, kFirstPassFunctionTolerance);
  SolveFramesInOrder(model, markers, filtered, first_options, kinematics, {}, rejected_in_frame, &first, start);
  const std::unique_ptr<MarkerKinematics> kin =
      kinematics ? kinematics->Clone() : std::make_unique<LegModelMarkerKinematics>(model);
  const TrialJointTargets targets =
      EstimateTrialJointTargets(model, markers, JointFitMarkers(model, set, filtered, markers), filtered,
                                options.joint_targets, first, kin.get());
  result.summary.solve_seconds = first.summary.solve_seconds;
  result.summary.joint_targets = targets.report;
  SolveFramesInOrder(model, markers, filtered, options, kinematics, targets, rejected_in_frame, &result, &first);
  return result;
}

void VisitFields(FunctionalJointTargetOptions& o, OptionVisitor& v) {
  v.Field({"enabled", "Functional joint centre and axis terms in the fit", kNoFlag}, &o.enabled);
  VisitChoice(v,
              {"estimator",
               "With --addbio-ik, where the joint terms come from: functional (SCoRE hip centres, hinge knee axes, "
               "fixed weights) or sphere_cylinder (AddBiomechanics' sphere and cylinder fits from a first IK, weights "
               "from their losses; capture/joint_fit.h)",
               "--joint-targets"},
              &o.estimator, kJointTargetEstimatorNames, "joint target estimator");
  VisitChoice(v, {"cylinder_start", "Initial directions of the cylinder fits: world or parent_coordinates", kNoFlag},
              &o.cylinder_start, kCylinderStartAxisNames, "cylinder start axis");
  v.Section({"fit", "The sphere and cylinder fits", kNoFlag}, [&] { VisitFields(o.fit, v); });
  v.Field({"hip_centre_weight", "Weight of the hip centre terms", kNoFlag}, &o.hip_centre_weight);
  v.Field({"knee_axis_weight", "Weight of the knee axis terms", kNoFlag}, &o.knee_axis_weight);
  v.Field({"ankle_centre_weight", "Weight of the ankle centre terms", kNoFlag}, &o.ankle_centre_weight);
  v.Field({"min_knee_rotation_range", "Smallest knee flexion range for its axis to be used, radians", kNoFlag},
          &o.min_knee_rotation_range);
  v.Field({"prior_weight", "Weight of the prior of the centre estimates", kNoFlag}, &o.prior_weight);
  v.Field({"estimate_min_frames", "Frames the estimates need", kNoFlag}, &o.estimate.min_frames);
  v.Field({"estimate_min_conditioning", "Smallest conditioning of the estimates' SCoRE system", kNoFlag},
          &o.estimate.min_conditioning);
}

void VisitFields(InverseKinematicsOptions& o, OptionVisitor& v) {
  v.Field({"max_iterations", "Levenberg-Marquardt iterations per frame", kNoFlag}, &o.max_iterations);
  v.Field({"function_tolerance", "Relative cost-change tolerance", kNoFlag}, &o.function_tolerance);
  v.Field({"parameter_tolerance", "Relative step tolerance", kNoFlag}, &o.parameter_tolerance);
  v.Field({"gradient_tolerance", "Gradient tolerance", kNoFlag}, &o.gradient_tolerance);
  v.Field({"min_markers_pelvis", "Valid pelvis markers a frame needs not to be flagged", kNoFlag},
          &o.min_markers_pelvis);
  v.Field({"min_markers_per_segment", "Valid markers each thigh, shank and foot needs", kNoFlag},
          &o.min_markers_per_segment);
  v.Field({"use_joint_limits", "Keep the joint angles within the model's limits", kNoFlag}, &o.use_joint_limits);
  v.Field({"locked_joints",
           "Joints held at 0 in IK, comma-separated, e.g. subtalar_angle_r,subtalar_angle_l (names: hip_flexion, "
           "hip_adduction, hip_rotation, knee_angle, ankle_angle, subtalar_angle with _r / _l)",
           "--lock"},
          &o.locked_joints);
  v.Field({"excluded_markers", "Markers seen but not fitted", kNoFlag}, &o.excluded_markers);
  v.Section({"joint_targets", "Functional joint centre and axis terms", "--"}, [&] { VisitFields(o.joint_targets, v); });
  v.Field({"filter_cutoff_hz", "Marker low-pass cut-off (zero-lag), Hz (0 = off; 10-15 for running and jumps)", "--cutoff"},
          &o.filter.cutoff_hz);
  v.Field({"filter_min_run_frames", "Runs of valid samples shorter than this are not filtered", kNoFlag},
          &o.filter.min_run_frames);
  v.Section({"gap_outliers", "Rejection of gap-edge outliers", kNoFlag}, [&] { VisitFields(o.gap_outliers, v); });
}

}  // namespace legtrack
