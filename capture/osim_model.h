// OpenSim model files (.osim XML) as leg models: the bodies, joint frames and axes and marker
// placements of the lower body of an OpenSim model, turned into our 12-joint LegModel so that IK and
// tracking can run on the same (scaled) model as a reference result; and the model's EXACT OpenSim
// kinematics (OsimChainKinematics, below: every joint's SpatialTransform evaluated as OpenSim does,
// the walker knee's coupled rotations and translations included) for IK that is compared with
// OpenSim's or AddBiomechanics' IK. Two kinematics of one file, then: the LegModel (pure revolute
// twists, the knee on a fitted fixed axis; what the tracker uses) and the exact chain (what
// ReadOsimLegModelAndChain hands to the IK, as the convert stage does with an .osim model). They
// share the pelvis frame, the angle signs and the marker indices, and agree to < 1e-9 m with the knees
// straight (tests/capture/osim_model_test.cc ExactChainMatchesOpenSimAtAnyKneeAngle).
//
// What is read (both file layouts, the joint and function types), what is built (segments, frames,
// zero pose, joints and signs, the fixed-axis knee of the LegModel and what it costs, markers, the
// stand-in surface, limits): docs/METHODS.md#capture-opensim-models-captureosim_modelh.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "capture/marker_kinematics.h"
#include "core/rigid.h"
#include "model/anthropometry.h"
#include "model/leg_model.h"
#include "model/model_generator.h"

namespace legtrack {

// OpenSim's cubic spline (SimmSpline and NaturalCubicSpline share it): interpolating cubic with the
// end conditions of Forsythe, Malcolm & Moler, "Computer Methods for Mathematical Computations"
// (1977): the third derivative at each end equals that of the cubic through the four end points, so
// cubic data are reproduced exactly (with 3 points: a parabola; with 2: a line). Note that despite
// its name this is not the "natural" (zero end curvature) spline. Outside [x_0, x_n-1] it extends
// linearly with the end slopes, as OpenSim does.
class OsimSpline {
 public:
  OsimSpline() = default;
  // x strictly increasing, same size as y, at least 2 points; InputError otherwise (`where` names
  // the element in messages).
  OsimSpline(std::vector<double> x, std::vector<double> y, const std::string& where = "spline");
  double Value(double x) const;
  // d/dx (for tests and Jacobians).
  double Derivative(double x) const;

 private:
  std::vector<double> x_, y_, b_, c_, d_;  // y + b dx + c dx^2 + d dx^3 on [x_i, x_i+1]
};

// One of our joints and the OpenSim coordinate that drives it.
struct OsimJointMapping {
  std::string joint;       // one of kJointNames
  std::string coordinate;  // the OpenSim coordinate name
  // Our angle = sign x the coordinate: +1, -1, or 0 to take the sign from the anatomical direction
  // of the axis (docs/METHODS.md).
  int sign = 0;
  // Range (radians, our sign convention) over which a joint that is not an exact revolute joint is
  // approximated by a fixed axis; empty (lower >= upper) means the joint must be exact (InputError
  // otherwise). Clipped to the coordinate's range in the file.
  double fit_lower = 0.0;
  double fit_upper = 0.0;
};

// One of our segments and the OpenSim body it is made of.
struct OsimSegmentMapping {
  std::string segment;  // our name (pelvis first; the parent must come before the child)
  std::string parent;   // our parent segment ("" for the pelvis)
  std::string body;     // the OpenSim body whose joint to `parent`'s body gives this segment's joints
  // Bodies welded to `body` (or to a body listed before them) at the zero value of their coordinates
  // (toes at mtp = 0; the torso and arms with WithFreeLumbar / WithFreeArms): their markers join this
  // segment.
  std::vector<std::string> welded_bodies;
};

// The table for gait2354 / gait2392 / Hamner / Rajagopal / Lai-Arnold style models: our names to
// OpenSim's (same names), sign from the axes, knee approximated over 0-70 deg of flexion.
std::vector<OsimJointMapping> DefaultOsimJointMappings();
// pelvis <- pelvis; thigh_s <- femur_s; shank_s <- tibia_s; talus_s <- talus_s; foot_s <- calcn_s
// with toes_s welded.
std::vector<OsimSegmentMapping> DefaultOsimSegmentMappings();

// How a TransformAxis function of the file is evaluated.
enum class OsimFunctionReading {
  // OpenSim's (default): PolynomialFunction coefficients are highest power first, as OpenSim
  // documents and evaluates them (the file's own comment says so).
  kOpenSim,
  // Nimble's (keenon/nimblephysics, the engine AddBiomechanics fits with): its OpenSim parser hands
  // the coefficients to a polynomial that takes them lowest power first (c0 + c1 x + c2 x^2 ...),
  // each times the MultiplierFunction scale. The rest of its reading of the parts that matter here
  // is OpenSim's (the walker knee's rotations as Rx Rz Ry in the order of the file's axes, offset
  // frames body-fixed XYZ, translations along the unit axes), and so is ours of them. For the walker
  // knee this turns the tibia at zero flexion by rotation2 = 0.6 deg and rotation3 = 1.4 deg (the
  // highest-power coefficients become constants) and reshapes the coupled rotations and
  // translations (rotation3, the tibia's turn about its long axis: 20 deg at 68 deg of flexion, 63
  // deg at 112; OpenSim's reading 14 and 15 deg). AddBiomechanics' IK results are poses of this
  // reading: its reported per-marker RMSE are reproduced on the shank markers only with it, to 0.05
  // mm (walking) and 0.09 mm (drop jumps) (tests/capture/convert_test.cc
  // TierAReferencePosesOnTheExactChain). Use it to compare with AddBiomechanics, not as a model of
  // the knee.
  kNimble,
};
std::string OsimFunctionReadingToString(OsimFunctionReading reading);  // "opensim", "nimble"
// InputError naming `where`, listing the valid names, for another name.
OsimFunctionReading StringToOsimFunctionReading(const std::string& name,
                                                const std::string& where = "osim function reading");

struct OsimReadOptions {
  // Which coordinate drives which of our joints, with sign and fit range. Must name all 12 joints
  // once each.
  std::vector<OsimJointMapping> joints = DefaultOsimJointMappings();
  // Which body makes which segment. Must give the 9 segments of the 12 joints' chain.
  std::vector<OsimSegmentMapping> segments = DefaultOsimSegmentMappings();
  // Sampling step of the fixed-axis fit (radians). (0, 5 deg]. Smaller costs time, changes little.
  double fit_step = 0.5 * 3.14159265358979323846 / 180.0;
  // Joint limits: the coordinate ranges of the file (true) or LiteratureJointLimits() (false; e.g.
  // for gait2354, whose ranges are +-120 deg of hip adduction).
  bool limits_from_file = true;
  // Coordinates locked in the file get the limits [value, value], their default_value, which IK holds
  // them at (true), or their range, free in IK (false).
  bool honour_locked = true;
  // Markers to keep (by name); empty keeps every marker on a kept body. A listed marker that is not
  // in the file, or not on a kept body, is an InputError.
  std::vector<std::string> marker_names;
  // The generated surface's resolution.
  MeshGeneratorOptions mesh;
  // How the file's functions are evaluated (default OpenSim's; see OsimFunctionReading). Applies to
  // the LegModel (its fixed-axis fit) and the exact chain alike; the summary notes it.
  OsimFunctionReading function_reading = OsimFunctionReading::kOpenSim;
  // Coordinates of welded bodies' joints that the EXACT chain keeps free (its extra coordinates,
  // MarkerKinematics::num_extra_coordinates, in this order), e.g. lumbar_extension, lumbar_bending,
  // lumbar_rotation with the torso welded to the pelvis (WithFreeLumbar): the welded body
  // then moves with them in the chain, its markers with it. The LegModel still welds it at 0 (its
  // markers are the segment's there), so the tracker's model is unchanged. A listed coordinate that
  // no welded body's joint has is an InputError. Default: none.
  std::vector<std::string> extra_coordinates;

  // InputError naming the field when an option is out of range or the tables are inconsistent
  // (unknown or repeated joint, a segment before its parent, ...).
  void Validate() const;
};

// `options` with the trunk (body `torso`) welded to the pelvis and the lumbar coordinates
// (lumbar_extension, lumbar_bending, lumbar_rotation: the gait2354 / gait2392 / Rajagopal /
// Lai-Arnold names) as extra coordinates: the LegModel is unchanged but for the trunk markers
// (pelvis markers there, at lumbar 0), the exact chain moves the trunk with them, so IK can fit the
// trunk markers through a free lumbar joint, as AddBiomechanics' whole-body IK does
// (the convert stage's free lumbar choice, convert.h LumbarChoice).
OsimReadOptions WithFreeLumbar(OsimReadOptions options);
// The lumbar coordinates WithFreeLumbar frees, in its (the extra coordinates') order.
inline constexpr const char* kLumbarCoordinateNames[3] = {"lumbar_extension", "lumbar_bending", "lumbar_rotation"};
// WithFreeLumbar and the arms: humerus, ulna and radius of each side welded (to the torso, in the
// LegModel at 0) and free in the exact chain through arm_flex, arm_add, arm_rot, elbow_flex and
// pro_sup (Rajagopal / Lai-Arnold names; a model without them is an InputError), so the elbow and
// wrist markers are fitted too (the convert stage's free-arms choice).
OsimReadOptions WithFreeArms(OsimReadOptions options);

// How one of our joints was made.
struct OsimJointReport {
  std::string joint;        // ours
  std::string coordinate;   // OpenSim's
  std::string osim_joint;   // the OpenSim joint it belongs to
  int sign = 1;             // our angle = sign x coordinate
  bool sign_from_axis = true;
  bool exact = true;        // false: approximated by a fixed axis (see approximations)
  bool locked = false;      // locked in the file
  JointLimit limit;         // ours, radians
};

// A joint approximated by a fixed axis, and how well (deviations over the fit range, metres).
struct OsimAxisApproximation {
  std::string joint;       // ours (knee_angle_r, knee_angle_l)
  std::string osim_joint;  // knee_r, walker_knee_r, ...
  double fit_lower = 0.0;  // radians, ours
  double fit_upper = 0.0;
  int samples = 0;
  // The child's proximal joint frame origin (the knee point on the tibia).
  double max_proximal_deviation = 0.0;
  double rms_proximal_deviation = 0.0;
  // The child's distal joint centre (the ankle centre), if the body has a child joint.
  double max_distal_deviation = 0.0;
  double rms_distal_deviation = 0.0;
  // Points further down the chain at their zero pose (the subtalar centre, the toes origin).
  double max_further_deviation = 0.0;
  // Angle between the fitted axis and the instantaneous rotation axis at the zero pose (radians).
  double axis_tilt = 0.0;
};

struct OsimReadSummary {
  std::string file;
  std::string model_name;
  int document_version = 0;  // OpenSimDocument Version (30000, 40000, ...)
  std::vector<std::string> bodies_read;     // OpenSim bodies our segments are made of (with welded)
  std::vector<std::string> bodies_dropped;  // the others (torso, arms, patellae)
  std::vector<OsimJointReport> joints;      // kJointNames order
  std::vector<OsimAxisApproximation> approximations;
  std::vector<std::string> coordinates_held;   // other coordinates, held at 0 (mtp, lumbar, ...)
  std::vector<std::string> extra_coordinates;  // free in the exact chain (OsimReadOptions::extra_coordinates)
  std::vector<std::string> ignored_joints;     // "name (type)" of joints off the lower body
  std::vector<std::string> ignored_coordinates;  // their coordinates (lumbar_extension, arm_flex_r, ...), file order
  std::vector<std::string> markers_kept;
  std::vector<std::pair<std::string, std::string>> markers_dropped;  // (marker, body)
  // Kept markers whose <fixed> is false. AddBiomechanics writes its tracking markers (clusters, the
  // lab's hip centres) so and its anatomical ones <fixed>true</fixed>; its final IK fits only the
  // latter (capture/inverse_kinematics.h FunctionalJointTargetOptions).
  std::vector<std::string> markers_not_fixed;
  // Kept markers on bodies the extra coordinates move (the trunk's with WithFreeLumbar).
  std::vector<std::string> markers_on_extra_bodies;
  std::vector<std::string> notes;
  // OpenSim's pelvis body frame to ours (x forward, y left, z up, origin midway between the hip
  // centres): p_in_pelvis = pelvis_from_opensim_pelvis * p_in_opensim_pelvis. Rotation (x, -z, y).
  Rigid3d pelvis_from_opensim_pelvis;
  AnthropometricMeasures measures;  // what the surface was generated from

  // A few lines for the terminal: bodies, markers kept/dropped, approximations in mm.
  std::string BriefReport() const;
};

// Whether WithFreeLumbar applies to the file `summary` was read from without it: the body `torso`
// dropped and the three lumbar coordinates among the ignored joints'.
bool HasFreeableLumbar(const OsimReadSummary& summary);
// The file's markers on the torso (OsimReadSummary::markers_dropped on body `torso`), those
// WithFreeLumbar would add (markers_on_extra_bodies), from a summary read without it.
std::vector<std::string> TorsoMarkers(const OsimReadSummary& summary);

// The exact OpenSim kinematics of the lower body of an .osim, as a MarkerKinematics over OUR pose
// parameters: world_from_pelvis of the LegModel's pelvis frame (OsimReadSummary::
// pelvis_from_opensim_pelvis), our 12 angles with the LegModel's signs (coordinate = sign x angle),
// the LegModel's marker indices. Every joint between the kept bodies is evaluated as OpenSim does
// (CustomJoint: parent_frame_from_child_frame = [R(a1, f1(q)) R(a2, f2(q)) R(a3, f3(q)) | sum fi(q) ai],
// PinJoint, WeldJoint), with coordinates we do not map held at 0 and welded bodies (toes) at their
// zero pose, so the walker knee's coupled ab/adduction, rotation and translations are followed
// exactly. Jacobian columns: for a coordinate driving rotation axes i (function fi, derivative
// fi') and translation axes k of a joint with parent frame P and child frame C (world), the point
// velocity is w x (p - o_C) + R_P sum_k fk' ak with w = R_P sum_i fi' R_<i ai (R_<i the rotations
// before axis i), o_C the child frame origin: exact, as the functions' derivatives are (OsimSpline::
// Derivative, polynomial and linear derivatives). Agrees with the LegModel of the same file to
// < 1e-9 m whenever the knees are straight (the fixed-axis approximation is exact there).
class OsimChainKinematics final : public MarkerKinematics {
 public:
  struct Data;  // the chain, immutable (capture/osim_model.cc)
  explicit OsimChainKinematics(std::shared_ptr<const Data> data);
  std::unique_ptr<MarkerKinematics> Clone() const override;
  int num_markers() const override;
  std::string Describe() const override;
  // The .osim it was read from and how its functions were read (for run records).
  const std::string& file() const;
  const std::string& sha256() const;  // SHA-256 of the file's bytes as read
  OsimFunctionReading function_reading() const;
  void LinearizeMarkers(const PoseParameters& q, std::span<const int> marker_ids,
                        std::span<Eigen::Vector3d> points_in_world,
                        std::span<PointPoseJacobian> J_point_pose) override;
  // Extra coordinates (OsimReadOptions::extra_coordinates): OpenSim's values (no sign change), the
  // file's ranges as limits (or +-pi without one). Their Jacobian columns are exact like the
  // others': the same twist construction on the welded body's joint.
  int num_extra_coordinates() const override;
  const std::vector<std::string>& extra_coordinate_names() const override;
  std::vector<JointLimit> extra_coordinate_limits() const override;
  bool MarkerMovesWithExtra(int marker) const override;
  void LinearizeMarkersWithExtra(const PoseParameters& q, std::span<const double> extra, std::span<const int> marker_ids,
                                 std::span<Eigen::Vector3d> points_in_world, std::span<PointPoseJacobian> J_point_pose,
                                 std::span<double> J_point_extra) override;
  // The extra coordinates of a row of OpenSim coordinates (absent ones 0), in extra_coordinate_names() order.
  std::vector<double> ExtraFromOpenSimCoordinates(const std::map<std::string, double>& coordinates) const;
  // The origin of each segment's OpenSim joint child frame (the hip, walker-knee, ankle and subtalar
  // centres: what Nimble's getJointWorldPositions gives), with the same exact Jacobians.
  void LinearizeJointCentres(const PoseParameters& q, std::span<const int> segments,
                             std::span<Eigen::Vector3d> centres_in_world,
                             std::span<PointPoseJacobian> J_point_pose) override;
  // The world pose of the OpenSim body of our segment `segment` (LegModel segment index) at `q`.
  Rigid3d WorldFromBody(const PoseParameters& q, int segment);
  // Our pose for OpenSim coordinate values (a row of an OpenSim IK .mot, radians and metres; absent
  // coordinates 0): the pelvis through the file's root joint (ground_pelvis) in OpenSim's ground,
  // turned into our world (x forward, y left, z up from OpenSim's X forward, Y up), the angles with
  // our signs. InputError when the pelvis has no CustomJoint to ground.
  LegPose PoseFromOpenSimCoordinates(const std::map<std::string, double>& coordinates) const;
  // Marker positions (world) at a pose (extra coordinates, when the chain has them: `extra`, or 0).
  std::vector<Eigen::Vector3d> MarkersInWorld(const LegPose& pose, std::span<const double> extra = {});

 private:
  // Poses every body at q (extra coordinates `extra`, or 0 when empty). Remembers the last
  // parameters: called again with the same ones (bit for bit) it does nothing, so that the IK's
  // marker and joint-centre costs, evaluated one after the other at the same point, pose the chain
  // once. `only_bodies` (optional): the caller reads only these bodies, so an update with other
  // extra coordinates serves when none of them lies below an extra coordinate.
  void Update(const PoseParameters& q, std::span<const double> extra = {}, std::span<const int> only_bodies = {});
  // A point fixed in body `body` (its coordinates `location`), posed at the last Update, and its
  // Jacobian (and, when `J_extra` is not null, its 3 x num_extra row-major extra columns).
  void LinearizePoint(int body, const Eigen::Vector3d& location, Eigen::Vector3d* point, PointPoseJacobian* J,
                      double* J_extra = nullptr) const;
  std::shared_ptr<const Data> data_;
  std::vector<Rigid3d> world_from_body_;
  bool posed_ = false;                 // world_from_body_ etc. hold the pose of posed_q_, posed_extra_
  PoseParameters posed_q_;
  std::vector<double> posed_extra_;    // as given to Update (empty: 0)
  std::array<Vector6d, kNumJoints> joint_twist_{};  // (w, v): d p / d angle = w x p + v
  std::vector<Vector6d> extra_twist_;               // the same per extra coordinate
  Eigen::Vector3d root_translation_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d root_left_jacobian_ = Eigen::Matrix3d::Identity();
};

// A LegModel and the exact chain of the same .osim (same options, same marker indices).
struct OsimLegModelAndChain {
  LegModel model;
  OsimChainKinematics chain;
};

// Reads an .osim into a model definition (InputError naming file:line and the element on bad
// input: malformed XML, a missing body or coordinate, a joint or function type we do not read, a
// joint that is not revolute and has no fit range, an axis off its anatomical direction).
LegModelDefinition ReadOsimLegModelDefinition(const std::filesystem::path& path,
                                              const OsimReadOptions& options = {},
                                              OsimReadSummary* summary = nullptr);
// The same, validated into a LegModel.
LegModel ReadOsimLegModel(const std::filesystem::path& path, const OsimReadOptions& options = {},
                          OsimReadSummary* summary = nullptr);
// Both: the LegModel (fixed-axis knee, for tracking) and the exact chain (for IK against OpenSim).
OsimLegModelAndChain ReadOsimLegModelAndChain(const std::filesystem::path& path, const OsimReadOptions& options = {},
                                              OsimReadSummary* summary = nullptr);
// The same from the file's text, already read (`path` names it in messages and the results): to
// build one file with different options (e.g. WithFreeLumbar or not) reading it once.
OsimLegModelAndChain ReadOsimLegModelAndChain(const std::filesystem::path& path, std::string text,
                                              const OsimReadOptions& options = {}, OsimReadSummary* summary = nullptr);

// ---- OpenSim IK setups (InverseKinematicsTool XML): the marker weights a reference IK used ------

struct OsimIkMarkerTask {
  std::string name;
  double weight = 1.0;
  bool apply = true;
};

struct OsimIkCoordinateTask {
  std::string name;          // OpenSim coordinate
  double weight = 1.0;
  bool apply = true;
  std::string value_type;    // "default_value", "manual_value", "from_file"
  double value = 0.0;        // for manual_value
};

struct OsimIkSetup {
  std::string file;
  std::string sha256;        // of the file's bytes as read
  std::string model_file;    // <model_file> as written
  std::string marker_file;
  std::vector<OsimIkMarkerTask> marker_tasks;
  std::vector<OsimIkCoordinateTask> coordinate_tasks;
  double start_time = -1e300, end_time = 1e300;  // <time_range>, when given
};

// Reads the IKTaskSet, time range and file names of an InverseKinematicsTool setup (4.x or 3.x;
// InputError naming file:line for malformed XML, a task without a name or a non-numeric weight).
OsimIkSetup ReadOsimIkSetup(const std::filesystem::path& path);

struct MarkerSet;
// `set` with the setup's marker weights, so that IK compares like with like with the reference: an
// entry named by an applied task (by name or alias) gets the task's weight and takes part in IK even
// if the set calls it virtual (the reference fitted it as a marker, e.g. AddBiomechanics' R_HJC);
// other entries get weight 0 (static-only entries are kept as they are). `unmatched` (optional)
// receives the applied tasks that name no entry (markers off the legs: C7, arms, ...).
MarkerSet WithOsimIkWeights(const MarkerSet& set, const OsimIkSetup& setup,
                            std::vector<std::string>* unmatched = nullptr);

}  // namespace legtrack
