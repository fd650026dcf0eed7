// Marker-based inverse kinematics per frame: the 18 pose parameters (pelvis pose + 12 joint angles)
// that minimise the weighted squared distances between the model's markers and the recorded ones,
//   min_{pose}  sum_i w_i |marker_i(pose) - measured_i|^2,   joint angles within the model's limits,
// optionally plus functional joint centre / axis terms (FunctionalJointTargetOptions, below),
// solved by Ceres (Levenberg-Marquardt, dense normal-equation Cholesky) with analytic marker Jacobians from a
// capture/marker_kinematics.h MarkerKinematics: the model's twist chain (model/kinematics.h
// LinearizeMarkers) by default, or e.g. the exact OpenSim chain of an .osim (capture/osim_model.h).
// Each frame starts from the previous frame's solution; the root unknowns are a small rotation and
// translation about that warm start (no rotation-vector singularity near |r| = pi).
//
// Extra coordinates: when the kinematics has them (MarkerKinematics::num_extra_coordinates, e.g. the
// lumbar joint of an .osim read with capture/osim_model.h WithFreeLumbar), they are solved with the
// pose as a third parameter block (bounded by their ranges with use_joint_limits, warm-started from
// the previous frame) and reported per frame (IkFrameResult::extra_coordinates). Markers they move
// (MarkerMovesWithExtra) count for no segment's gap flag and not for the starting pelvis fit.
//
// Gaps: a missing marker simply drops out of the frame's sum. A frame is FLAGGED (its angles are
// reported but must not be used: the convert stage leaves flagged frames out of every output that
// feeds the prior) when a segment carries fewer valid markers than `min_markers_pelvis` (pelvis) or
// `min_markers_per_segment` (thighs, shanks, feet; the talus has no markers and counts with its foot),
// capped by the number of IK markers the set puts on that segment. Why these numbers, and the root
// parameterisation: docs/METHODS.md#capture-inverse-kinematics-captureinverse_kinematicsh.
// A flagged frame says why (IkFrameResult::flag_causes: which segment, how many markers it had and
// needed, which were missing; or that no marker was seen, or that the pelvis could not be placed);
// capture/flag_reasons.h groups them per trial for people.
//
// Units: metres, radians, seconds. Frames: world z up (capture/marker_recording.h), poses as in
// core/joints.h. No Ceres type appears in this header.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "capture/functional_joint.h"
#include "capture/joint_fit.h"
#include "capture/marker_filter.h"
#include "capture/marker_outliers.h"
#include "capture/marker_recording.h"
#include "core/joints.h"
#include "model/leg_model.h"
#include "model/motion.h"

namespace legtrack {

struct MarkerSet;
class MarkerKinematics;

// Functional joint targets (opt-in; the joint terms of AddBiomechanics' IK): SolveTrial
// runs a first IK pass without them, estimates joint centres and axes from the trial's own markers
// and that pass, and fits again with, per frame, residuals that pull the model's joint centres
// (MarkerKinematics::LinearizeJointCentres) onto them: sqrt(weight) P (centre(pose) - target), P = I
// for a centre, I - a a^T for an axis (the centre's distance from the line). Residuals are in metres
// like the markers', so a weight of 1 counts a joint centre like a marker of weight 1. Two estimators
// (`estimator`); a joint that gets no term is listed with the reason in IkSummary::joint_targets.
//
// How AddBiomechanics computes its joint terms, how ours follow it (kSphereCylinder) or not
// (kFunctional), the weights chosen and what they bring against its IK:
// docs/METHODS.md#capture-inverse-kinematics-captureinverse_kinematicsh.
//
// Which estimates give the joint targets (FunctionalJointTargetOptions::estimator).
enum class JointTargetEstimator {
  // "functional": SCoRE hip centres with the first pass' prior and rotational knee hinge axes
  // (capture/functional_joint.h), the fixed weights below.
  kFunctional,
  // "sphere_cylinder" (default): AddBiomechanics' sphere and cylinder fits started from the first
  // pass, one term per joint with its weight from the fits' losses (capture/joint_fit.h).
  kSphereCylinder,
};
std::string JointTargetEstimatorToString(JointTargetEstimator estimator);  // "functional", "sphere_cylinder"
// InputError naming `where` for another name.
JointTargetEstimator StringToJointTargetEstimator(const std::string& name,
                                                  const std::string& where = "ik.joint_targets.estimator");

// Where the cylinder fits' initial directions come from (kSphereCylinder): the axis of the rotation a
// joint gives its child at the first pass, per frame (below 0.1 rad turned, AddBiomechanics'
// threshold: the previous frame's axis; signs kept continuous). It differs in which coordinates.
enum class CylinderStartAxis {
  // "world": the axis in the world, the direction the joint turns about (before the first frame
  // that turns 0.1 rad, the first such frame's axis).
  kWorld,
  // "parent_coordinates": AddBiomechanics' start (nimblephysics CylinderFitJointAxisProblem): the log
  // map of the child body's rotation relative to its parent body (DART's Joint::getRelativeTransform,
  // offset frames included), its coordinates in the PARENT BODY frame handed to the fit as OpenSim
  // ground coordinates (here turned into our world by capture/marker_recording.h WorldFromFileAxes(kY));
  // before the first frame that turns 0.1 rad, OpenSim's x axis. The body frames are the exact chain's
  // (OsimChainKinematics::WorldFromBody) when the IK runs on one, else the leg model's segment frames
  // (for a model read from an .osim, OpenSim's body frames with their axes relabelled as ours, so
  // their coordinates are taken as world ones as they are; the walker knee's fixed-axis approximation
  // turns the knee's start by about 10 deg, and on it walking subtalar in tier (a) reached 3.4 deg
  // against 1.6 on the exact chain).
  kParentCoordinates,
};
std::string CylinderStartAxisToString(CylinderStartAxis axis);  // "world", "parent_coordinates"
// InputError naming `where` for another name.
CylinderStartAxis StringToCylinderStartAxis(const std::string& name,
                                            const std::string& where = "ik.joint_targets.cylinder_start");

struct FunctionalJointTargetOptions {
  bool enabled = false;
  JointTargetEstimator estimator = JointTargetEstimator::kSphereCylinder;
  // The cylinder fits' initial directions (kSphereCylinder; default kParentCoordinates, AddBiomechanics').
  CylinderStartAxis cylinder_start = CylinderStartAxis::kParentCoordinates;
  // The sphere / cylinder fits and their weights (estimator kSphereCylinder; AddBiomechanics' values).
  SphereCylinderFitOptions fit;
  double hip_centre_weight = 0.3;    // >= 0
  double knee_axis_weight = 0.3;     // >= 0
  double ankle_centre_weight = 0.0;  // >= 0
  // Smallest knee flexion range over the trial for its axis to be used (radians, > 0; default 20 deg;
  // kFunctional).
  double min_knee_rotation_range = 20.0 * 3.14159265358979323846 / 180.0;
  // Weight of the prior of the centre estimates (capture/functional_joint.h FunctionalJointPrior):
  // the model's joint centres at a first pass of the IK without targets, stopped coarser (relative
  // cost change and step 1e-4; the tier (a) figures do not move). So the option costs that pass and
  // a second one whose frames start from the first pass' poses, plus the estimates: 3,550 frames/s
  // on one core with kFunctional, 2,570 with kSphereCylinder (its 8 fits of 500 steps a trial),
  // against 6,000 without the option (1.7x / 2.3x the time), bench/convert_bench.cc
  // OsimModel/[234] (docs/VALIDATION.md speed table). kFunctional only. >= 0; 0: plain SCoRE.
  double prior_weight = 0.01;
  // Frames and conditioning the estimates need (capture/functional_joint.h).
  FunctionalJointOptions estimate;
  void Validate() const;
};

struct InverseKinematicsOptions {
  // Levenberg-Marquardt iterations per frame (>= 1). With the warm start a walking frame converges in
  // 3-6; the first frame of a trial (started from the zero pose) may need 20-40.
  int max_iterations = 50;
  // Ceres' relative cost-change tolerance (> 0). 1e-10 leaves angle changes far below 0.001 degree.
  double function_tolerance = 1e-7;
  // Ceres' relative step tolerance (> 0).
  double parameter_tolerance = 1e-7;
  // Ceres' gradient tolerance (> 0).
  double gradient_tolerance = 1e-12;
  // Minimum valid markers on the pelvis for a frame not to be flagged (>= 3; see the file comment).
  int min_markers_pelvis = 3;
  // Minimum valid markers on each thigh, shank and foot (>= 1; default 2, see the file comment).
  int min_markers_per_segment = 2;
  // Keep the joint angles within the model's limits (Ceres parameter bounds). Off only for tests.
  // A joint whose limits are equal (lower == upper: locked by the model, e.g. an .osim coordinate
  // with <locked>true</locked>, capture/osim_model.h) is held at that value whatever this says.
  bool use_joint_limits = true;
  // Joints held at their initial value (0 unless a warm start says otherwise), by name (kJointNames),
  // e.g. subtalar_angle_r when a marker set cannot resolve it. Default: none. (Joints the model
  // locks are held at their locked value without being named here.)
  std::vector<std::string> locked_joints;
  // Hold the pelvis pose at each frame's starting pose (SolveTrial's `start_poses`, or the warm
  // start): only the joint angles are solved. For conditional fits, e.g. how much of the leg angles'
  // difference from a reference is its pelvis (tests/capture/convert_test.cc). Default off.
  bool lock_pelvis = false;
  // Markers (by name) seen but not fitted: they keep their place in the outputs and their errors are
  // reported (apart from the fitted markers': IkFrameResult::excluded_rms_error), they count for the
  // gap flags and they feed the functional joint estimates, but they have no residual in the fit
  // (e.g. AddBiomechanics' tracking markers, see FunctionalJointTargetOptions). A name no IK marker
  // has is ignored. Default: none.
  std::vector<std::string> excluded_markers;
  // Functional joint centre / axis terms (default off).
  FunctionalJointTargetOptions joint_targets;
  // Low-pass filter applied to the markers before IK (default: zero-lag 4th-order Butterworth at
  // 6 Hz; cutoff_hz = 0 turns it off). See capture/marker_filter.h.
  MarkerFilterOptions filter;
  // Rejection of marker samples next to gaps that disagree with the marker's trajectory, applied
  // before the filter (default on, 3 cm; capture/marker_outliers.h). Rejected samples count as missing.
  GapOutlierOptions gap_outliers;

  // Throws InputError naming the field ("ik.max_iterations") and its rule when a value is invalid.
  void Validate() const;
};

// The IK options as declared fields (core/option_fields.h), the filter's and the estimates' fields
// flat (filter_cutoff_hz, filter_min_run_frames; estimate_min_frames, estimate_min_conditioning);
// only the low-pass cut-off, the locked joints and the joint target estimator have command-line names.
// lock_pelvis (a library caller's conditional fits) is not among them.
class OptionVisitor;
void VisitFields(FunctionalJointTargetOptions& options, OptionVisitor& visit);
void VisitFields(InverseKinematicsOptions& options, OptionVisitor& visit);

// A target for a model joint centre in one frame (see FunctionalJointTargetOptions): the residual
// sqrt(weight) P (centre(pose) - point), P = I for a point target, I - a a^T for an axis target (the
// centre's distance from the line through `point` along the unit `axis`).
struct JointCentreTarget {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // world, m
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();   // unit for an axis target, zero for a point target
  double weight = 0.0;                              // 0: no target this frame
};

// One marker the IK fits: a model marker (index into model.marker()), the recording column it is
// compared with (-1: absent in this recording) and its weight (> 0).
struct IkMarker {
  std::string name;
  int model_marker = -1;
  int recording_marker = -1;
  double weight = 1.0;
};

// One reason why a frame was flagged (IkFrameResult::flag_causes).
struct IkFlagCause {
  enum class Kind {
    // No IK marker is valid in the frame (the subject is out of view): no segment cause is listed.
    kNoMarkers,
    // A segment carries fewer valid markers than needed (the gap flags of the file comment).
    kSegmentMarkers,
    // The pelvis cannot be placed to start the frame from (InitialPoseFromPelvis): fewer than 3 of its
    // markers are valid, or they lie on one line. Listed only when the pelvis has no kSegmentMarkers
    // cause already.
    kPelvisStart,
    // The solver returned no usable solution.
    kSolver,
  };
  Kind kind = Kind::kSegmentMarkers;
  std::string segment;  // kSegmentMarkers, kPelvisStart: the model's segment name; else empty
  int num_seen = 0;     // valid markers on the segment in the frame
  int num_needed = 0;   // markers it needs
  // The segment's IK markers not valid in the frame (missing, or rejected as gap-edge outliers), in
  // IK marker order.
  std::vector<std::string> missing;
  std::string solver_message;  // kSolver: why, one line in our words (not Ceres' own text)
  // One line: "foot_r has 1 of the 2 markers needed (missing RHEE, RTOE)", "no marker of the set
  // seen", "pelvis markers seen (3) lie on one line: it cannot be placed", "solver: <message>".
  std::string ToString() const;
};
// "no_markers", "segment_markers", "pelvis_start", "solver" (convert.yaml); InputError naming `where`
// for another name.
std::string IkFlagCauseKindToString(IkFlagCause::Kind kind);
IkFlagCause::Kind StringToIkFlagCauseKind(const std::string& name, const std::string& where = "flag cause kind");

struct IkFrameResult {
  LegPose pose;
  // True when the frame has too few markers on a segment, or the pelvis cannot be placed to start
  // from, or the solver failed: `flag_causes` says why (which segment, how many markers it had and
  // needed, which were missing); FlagReason() is the same as one line. Empty when not flagged.
  bool flagged = false;
  std::vector<IkFlagCause> flag_causes;
  // The causes' ToString joined by "; " ("" when not flagged).
  std::string FlagReason() const;
  // Whether the frame lacks the pelvis (no marker seen, or a pelvis cause): the next frame then
  // starts from the pelvis markers rather than from this frame's pose. `pelvis`: the root segment's name.
  bool LacksPelvis(const std::string& pelvis) const;
  // The fit's quality: over the FITTED markers (valid, not excluded; InverseKinematicsOptions::
  // excluded_markers).
  int num_markers = 0;       // valid fitted markers
  double rms_error = 0.0;    // m, unweighted RMS distance over the valid fitted markers
  double max_error = 0.0;    // m
  int max_error_marker = -1; // index into the IK markers
  // The same over the valid EXCLUDED markers (seen, not fitted): how far the fit leaves them, not a
  // measure of the fit. NaN / -1 when none is valid in the frame (or none is excluded).
  int num_excluded_markers = 0;
  double excluded_rms_error = std::numeric_limits<double>::quiet_NaN();  // m
  double excluded_max_error = std::numeric_limits<double>::quiet_NaN();  // m
  int excluded_max_error_marker = -1;  // index into the IK markers
  int iterations = 0;
  bool converged = false;
  // Distance per IK marker (m), NaN where the marker is missing in the frame (a rejected sample is
  // missing: its error is NaN too).
  std::vector<double> marker_errors;
  // IK markers (indices into the IK markers) whose sample in this frame was rejected as a gap-edge
  // outlier (SolveTrial, capture/marker_outliers.h); they are not used and not in the errors above.
  std::vector<int> rejected_markers;
  // The kinematics' extra coordinates at the solution (MarkerKinematics::num_extra_coordinates, e.g.
  // the lumbar joint; OpenSim's values, radians), empty without. Nuisance parameters of the fit:
  // not part of the pose.
  std::vector<double> extra_coordinates;
};

// Numerical outcome of one trial (Ceres Solver::Summary style).
struct IkSummary {
  std::string trial;
  int num_frames = 0;
  int num_flagged = 0;
  int num_not_converged = 0;   // hit max_iterations (still reported, not flagged)
  // Marker errors are over the markers FITTED in each frame: valid samples that were not rejected,
  // of markers not excluded (InverseKinematicsOptions::excluded_markers).
  double mean_rms_error = 0.0; // m, over unflagged frames
  double max_rms_error = 0.0;  // m, worst unflagged frame
  double max_error = 0.0;      // m, worst single fitted marker in an unflagged frame
  std::string max_error_marker;
  // The excluded markers' errors, apart (0 / empty when no marker is excluded): the number of IK
  // markers excluded, the mean over unflagged frames of their per-frame RMS and the worst one.
  int num_excluded_markers = 0;
  double excluded_mean_rms_error = 0.0;  // m
  double excluded_max_error = 0.0;       // m
  std::string excluded_max_error_marker;
  int num_rejected_samples = 0;  // IK marker samples rejected as gap-edge outliers (all frames)
  double mean_iterations = 0.0;
  double solve_seconds = 0.0;  // wall time of the solves (filtering excluded)
  // With joint targets on: one line per joint ("hip_r centre: SCoRE over 131 frames: residual RMS ..."
  // or why it has none); the joints that got targets; and per such joint the RMS distance (m) of the
  // model's joint centre from its target at the solution (for an axis, from the line), over the
  // unflagged frames with a target. solve_seconds then counts both passes (the prior's and the fit).
  std::vector<std::string> joint_targets;
  std::vector<std::string> joint_target_names;
  std::vector<double> joint_target_rms;
  double FramesPerSecond() const { return solve_seconds > 0 ? num_frames / solve_seconds : 0.0; }
  // At least one unflagged frame.
  bool IsSolutionUsable() const { return num_frames > num_flagged; }
  std::string BriefReport() const;
};

struct IkTrialResult {
  std::vector<std::string> marker_names;  // the IK markers, in marker_errors order
  std::vector<bool> marker_excluded;      // per IK marker: excluded from the fit (seen, not fitted)
  // Per IK marker: its first and last frame with a valid sample as the IK saw it (gap-edge outliers
  // rejected), {-1, -1} when it has none. A marker missing between them is in a gap; before or after
  // them it is not in view yet or any more (capture/flag_reasons.h tells the two apart).
  std::vector<std::pair<int, int>> marker_valid_span;
  std::vector<std::string> extra_coordinate_names;  // the kinematics', in extra_coordinates order
  std::vector<double> times;              // s, per frame (the recording's)
  std::vector<IkFrameResult> frames;
  IkSummary summary;
  // The poses as a Motion (every frame, flagged ones included; check `frames[i].flagged`).
  Motion ToMotion() const;
};

// A reusable per-frame solver for one model and marker list: the Ceres problem, the kinematic state
// and every buffer are built once, so SolveFrame allocates nothing of its own (Ceres' per-solve
// bookkeeping aside). Not thread-safe; one per thread.
class InverseKinematics {
 public:
  // `markers` must name valid model markers with weight > 0. Validates the options. The markers are
  // posed by `kinematics` (cloned; capture/marker_kinematics.h, e.g. the exact OpenSim chain of an
  // .osim) or, when null, by the model's own twist chain. The model gives the marker segments (for
  // the gap flags), the joint limits and the pelvis markers of the starting pose in either case.
  // `target_segments`: the joints (by child segment, LegModel indices) that SolveFrame may be given
  // JointCentreTarget for, in that order.
  InverseKinematics(const LegModel& model, std::vector<IkMarker> markers, const InverseKinematicsOptions& options,
                    const MarkerKinematics* kinematics = nullptr, std::vector<int> target_segments = {});
  ~InverseKinematics();
  InverseKinematics(const InverseKinematics&) = delete;
  InverseKinematics& operator=(const InverseKinematics&) = delete;

  const std::vector<IkMarker>& markers() const;
  // Solves one frame. `measured[i]` is IK marker i's position (m, world; NaN = missing), `initial`
  // the warm start. The result's marker_errors has one entry per IK marker. A flagged frame's causes
  // are the only allocations (MarkerShortfalls, and a solver failure).
  // `targets`: empty, or one per target segment (weight 0 where a joint has none this frame).
  // `initial_extra`: the extra coordinates' start (empty: 0), when the kinematics has them.
  void SolveFrame(std::span<const Eigen::Vector3d> measured, const LegPose& initial, IkFrameResult* result,
                  std::span<const JointCentreTarget> targets = {}, std::span<const double> initial_extra = {});
  // The gap flags of one frame as SolveFrame sets them (`measured` as there): a kNoMarkers cause when
  // no IK marker is valid, else a kSegmentMarkers cause per segment short of markers (segment order);
  // empty when every segment has enough.
  std::vector<IkFlagCause> MarkerShortfalls(std::span<const Eigen::Vector3d> measured) const;
  // The kinematics' extra coordinates, solved with the pose (0 without).
  int num_extra_coordinates() const;
  // The model's joint centres of the target segments at the last solution (world, m).
  const std::vector<Eigen::Vector3d>& joint_centres() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The IK markers of a set for a model and a recording: every set entry with UsedInIk() that the model
// has a marker of (by name); recording_marker from the set's name/alias match (-1 when absent).
std::vector<IkMarker> IkMarkersForRecording(const LegModel& model, const MarkerSet& set,
                                            const MarkerRecording& recording);

// A starting pose for a frame: the pelvis by a least-squares rigid fit (Kabsch) of the model's pelvis
// markers at the zero pose to the measured ones (needs >= 3 valid pelvis markers), legs at 0.
// False when fewer than 3 pelvis markers are valid or they lie on a line (RigidFitSummary rank < 2:
// the rotation about the line would be arbitrary).
bool InitialPoseFromPelvis(const LegModel& model, const std::vector<IkMarker>& markers,
                           std::span<const Eigen::Vector3d> measured, LegPose* pose);

// Rejects gap-edge outliers (options.gap_outliers), filters the recording (options.filter), then solves every frame in order with the warm start; the
// first frame, and any frame after a pelvis-flagged one, starts from InitialPoseFromPelvis. With
// options.joint_targets on: a first pass so, the joint estimates (with its joint centres as priors),
// then a second pass with the targets, each frame started from the first pass' pose where that
// frame was not flagged. `kinematics` as for InverseKinematics (null: the model's twist chain).
// `start_poses` (optional, one per recording frame): every frame (of both passes) starts from its
// pose there instead of the last frame's solution (with options.lock_pelvis: the pelvis held there).
IkTrialResult SolveTrial(const LegModel& model, const MarkerSet& set, const MarkerRecording& recording,
                         const InverseKinematicsOptions& options, const MarkerKinematics* kinematics = nullptr,
                         const std::vector<LegPose>* start_poses = nullptr);

}  // namespace legtrack
