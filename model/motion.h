// Procedural leg motion, so the project has motion without any external file: a walking cycle built
// from published normative joint-angle curves and a jumping-jack cycle from a parametric model, each
// with a pelvis trajectory over the floor. The motions serve as training sets for the pose prior, as
// ground truth for synthetic sessions, and as demo input for posing the leg model.
//
// Frames and units (DESIGN.md): world z up, floor at z = 0, metres, radians, seconds. Joint angles in
// kJointNames order with the anatomical signs of core/joints.h (knee flexion positive, left side
// mirrored). The pelvis pose is world_from_pelvis; this file assumes the pelvis frame of the leg model
// is x anterior, y left, z superior with its origin at the level of the hip-joint centres, so the
// identity rotation is a subject standing upright facing world +x. Pelvis angles of the options:
//   tilt      rotation about the pelvis y axis, + anterior tilt (top of the pelvis forward),
//   obliquity rotation about the pelvis x axis, + left side up,
//   rotation  rotation about the world z axis,  + towards the left (right side forward),
// composed as R = Rz(heading + rotation) * Ry(tilt) * Rx(obliquity).
//
// How the walking cycle (normative curves, stride-to-stride variation, pelvis) and the jumping
// jacks (contact and flight phases, ballistic pelvis) are built:
// docs/METHODS.md#model-procedural-motion-modelmotionh.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/joints.h"

namespace legtrack {

enum class MotionKind { kWalking, kJumpingJack };
// "walking", "jumping_jack".
std::string MotionKindToString(MotionKind kind);
// Inverse of MotionKindToString; throws InputError naming `where` and listing the accepted names.
MotionKind StringToMotionKind(const std::string& text, const std::string& where = "");

// What the generator does when a generated angle leaves its joint limit.
enum class JointLimitPolicy { kReject, kClamp };
// "reject", "clamp" (and the inverse, throwing InputError naming `where` and listing the accepted names).
std::string JointLimitPolicyToString(JointLimitPolicy policy);
JointLimitPolicy StringToJointLimitPolicy(const std::string& text, const std::string& where = "");

// A sampled motion: one pose per frame. Frames are numbered first_frame, first_frame + 1, ...
struct Motion {
  // Nominal frame rate, Hz (the rate the motion was generated or recorded at).
  double sample_rate = 60.0;
  // Number of the first frame in files (the `frame` column of angles.csv).
  int first_frame = 0;
  // Time of each frame, seconds, strictly increasing.
  std::vector<double> times;
  // Pose of each frame: world_from_pelvis (world z up, floor z = 0) and the 12 joint angles.
  std::vector<LegPose> poses;

  size_t NumFrames() const { return poses.size(); }
  // The 12 joint angles of every frame as rows (radians), e.g. for a training set.
  std::vector<JointAngles> JointAngleRows() const;
};

// Amplitude factors per joint group, applied about each curve's cycle mean (1 = published curve).
struct WalkingAmplitudes {
  double hip_flexion = 1.0;     // sagittal hip, both sides; range [0, 3]
  double hip_adduction = 1.0;   // frontal hip
  double hip_rotation = 1.0;    // transverse hip
  double knee = 1.0;            // knee flexion
  double ankle = 1.0;           // ankle dorsi/plantarflexion
  double subtalar = 1.0;        // subtalar inversion/eversion
  double pelvis = 1.0;          // pelvis tilt, obliquity, rotation and its lateral/vertical excursions
};

struct WalkingOptions {
  // Walking speed, m/s (the belt speed on a treadmill). Default 1.37 m/s = 82 m/min, the mean free
  // walking speed of adults in Perry & Burnfield, "Gait Analysis", 2nd ed. 2010. Range (0, 3].
  double speed = 1.37;
  // Cadence, steps per minute (two steps per stride). Default 113, Perry & Burnfield's adult mean.
  // Set to 0 to derive it from stride_length instead: cadence = 120 * speed / stride_length.
  double cadence = 113.0;
  // Stride length, m (two steps). 0 (default): derived, stride_length = speed * 120 / cadence.
  // Give either cadence or stride_length, not both.
  double stride_length = 0.0;
  // Walk on the spot (pelvis x fixed, the feet slide back as on a treadmill) instead of over ground.
  bool treadmill = false;
  // Joint-group amplitude factors (1 = published mean curve).
  WalkingAmplitudes amplitudes;
  // Peak-to-peak vertical and lateral excursion of the pelvis, m, before amplitudes.pelvis. Default
  // 0.04 m each: the body's centre of mass moves about 4-5 cm up and down (twice per stride) and
  // side to side (once per stride) at free speed (Saunders, Inman & Eberhart 1953; Perry & Burnfield
  // 2010). Range [0, 0.2].
  double vertical_excursion = 0.04;
  double lateral_excursion = 0.04;
  // Cycle-to-cycle variation (standard deviations; 0 disables, giving an exactly repeated loop).
  // Stride-time coefficient of variation: healthy adults show about 2% (Hausdorff et al. 1995,
  // J Appl Physiol 78:349). Range [0, 0.2].
  double stride_time_cv = 0.02;
  // Relative standard deviation of each joint's amplitude per stride. Range [0, 0.5].
  double amplitude_cv = 0.05;
  // Standard deviation of each joint's offset per stride, radians (default 1 deg). Range [0, 0.2].
  double offset_sd = 0.017453292519943295;
};

struct JumpingJackOptions {
  // Jumps per minute (two jumps, out and in, per cycle). Default 120 (a brisk 1 s cycle). (0, 300].
  double jump_rate = 120.0;
  // Apex height of a flight between equal take-off and landing heights, m; sets the flight time
  // t_f = sqrt(8 h / g). Default 0.08 (t_f = 0.26 s). Must leave t_c = 60 / jump_rate - t_f >= 0.1 s
  // of contact per jump.
  double jump_height = 0.08;
  // Hip abduction with the feet apart, radians (default 20 deg: feet about 0.8 m apart for 1.70 m).
  double hip_abduction = 0.3490658503988659;
  // External hip rotation with the feet apart (toes out), radians (default 5 deg).
  double hip_external_rotation = 0.08726646259971647;
  // Peak knee flexion in contact, radians. 0 (default): derived so that the foot is flat on the
  // floor at mid contact (docs/METHODS.md#model-procedural-motion-modelmotionh); typically 40-60 deg.
  double knee_flexion = 0.0;
  // Knee and hip flexion in flight, radians (default 5 and 3 deg).
  double flight_knee_flexion = 0.08726646259971647;
  double flight_hip_flexion = 0.05235987755982988;
  // Ankle plantarflexion in flight and at touchdown / take-off, radians (positive number; default
  // 20 deg: landing and pushing off on the ball of the foot). Range [0, 50 deg]. Larger values
  // raise the touchdown height and leave less of the landing dip to the knees.
  double ankle_plantarflexion = 0.3490658503988659;
  // Fraction of the contact knee flexion taken up by ankle dorsiflexion (the rest by hip flexion:
  // the shank and thigh tilts of a flat-footed squat). Default 0.4, a hip-dominant landing that
  // keeps the ankle within the 20 deg AAOS dorsiflexion limit. Range [0, 1].
  double ankle_share = 0.4;
  // Relative standard deviation of the angle amplitudes per cycle (abduction, rotation, knee, hip,
  // ankle; timing and pelvis heights are not varied). Default 0.05; 0 repeats the cycle exactly.
  double amplitude_cv = 0.05;
};

struct MotionOptions {
  MotionKind kind = MotionKind::kWalking;
  // Output frame rate, Hz. Default 60, the paper's camera rate and the training-set rate of
  // DESIGN.md (the kernel-width rule depends on it). Range (0, 10000].
  double sample_rate = 60.0;
  // Number of cycles (walking: strides; jumping jack: out-and-in cycles). Range [1, 100000].
  int num_cycles = 4;
  // Seed of the cycle-to-cycle variation; the same seed gives identical motion on every platform
  // (mt19937_64 with our own normal deviates, not std::normal_distribution).
  uint64_t random_seed = 1;
  // Body height, m, for the default segment lengths (Drillis & Contini ratios). Default 1.70 m.
  double body_height = 1.70;
  // Height of the pelvis origin (hip-joint centres) above the floor when standing, m. 0 (default):
  // 0.530 * body_height (greater trochanter height, Drillis & Contini 1966 via Winter 2009 Fig. 4.1),
  // 0.901 m for 1.70 m. Set it when the leg model's pelvis origin sits elsewhere.
  double pelvis_height = 0.0;
  // Start of the pelvis on the floor plane (world x, y), m, and direction of progression, radians
  // about world z from +x.
  double start_x = 0.0;
  double start_y = 0.0;
  double heading = 0.0;
  // Joint limits every generated angle must respect (default: LiteratureJointLimits()), and what
  // to do with an angle outside them: reject (InputError naming the joint, limit, value and frame)
  // or clamp.
  std::array<JointLimit, kNumJoints> joint_limits = LiteratureJointLimits();
  JointLimitPolicy limit_policy = JointLimitPolicy::kReject;

  WalkingOptions walking;
  JumpingJackOptions jumping_jack;

  // Throws InputError naming the first invalid field ("motion.walking.speed"), its value and range.
  // Also refuses a request of more than kMaxGeneratedFrames frames (num_cycles x cycle time x
  // sample_rate), saying what it would cost.
  void Validate() const;
  // pelvis_height, or its default from body_height.
  double ResolvedPelvisHeight() const;
};

class OptionVisitor;
// The fields of the motion options as declared options (core/option_fields.h). MotionOptions's
// joint_limits are not among them (a model file gives them).
void VisitFields(WalkingOptions& options, OptionVisitor& visit);
void VisitFields(JumpingJackOptions& options, OptionVisitor& visit);
void VisitFields(MotionOptions& options, OptionVisitor& visit);

// The most frames GenerateMotion makes (about 200 MB of poses).
inline constexpr double kMaxGeneratedFrames = 1e6;

// Generates the motion the options describe. Validates the options first; throws InputError when
// an angle leaves its limit under JointLimitPolicy::kReject. Frames at t = i / sample_rate for
// every i with the cycle phase below num_cycles.
Motion GenerateMotion(const MotionOptions& options);

// ---- Building blocks, public for tests and for users who want the curves themselves ----------

// A periodic cubic spline on [0, 1): C2, value at knots equal to the given values.
class PeriodicSpline {
 public:
  PeriodicSpline() = default;
  // knots: strictly increasing in [0, 1); values at the knots. At least 3 knots.
  PeriodicSpline(std::vector<double> knots, std::vector<double> values);
  double Value(double phase) const;
  double Derivative(double phase) const;   // d/dphase
  double SecondDerivative(double phase) const;
  // Mean over one period (exact integral of the cubic pieces).
  double Mean() const;

 private:
  int Segment(double phase, double* local) const;
  std::vector<double> knots_, values_, second_;  // second_: second derivatives at the knots
};

// The normative right-leg curve of one of the six leg joints (0 = hip_flexion ... 5 = subtalar, the
// kJointNames order of one side), radians, as a function of the gait-cycle phase (0 = right heel
// strike). The left leg uses phase + 0.5.
const PeriodicSpline& NormativeWalkingCurve(int leg_joint);
// All 12 angles at a phase with amplitudes 1 and no variation, radians.
JointAngles NormativeWalkingAngles(double phase);

}  // namespace legtrack
