#include "model/motion.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/text.h"
#include "model/anthropometry.h"

namespace legtrack {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kGravity = 9.80665;  // m/s^2, standard gravity

// Segment ratios of body height H: model/anthropometry.h (Drillis & Contini 1966 via Winter 2009).
constexpr double kHipHeightRatio = drillis_contini::kHipHeight;
constexpr double kThighRatio = drillis_contini::kThighLength;
constexpr double kShankRatio = drillis_contini::kShankLength;
constexpr double kAnkleHeightRatio = drillis_contini::kAnkleHeight;
constexpr double kFootLengthRatio = drillis_contini::kFootLength;
// Ankle to the ball of the foot as a fraction of the foot length: our estimate (the ankle sits
// about a quarter of the foot length in front of the heel).
constexpr double kForefootLeverFraction = 0.75;

// ---- Normative walking curves -----------------------------------------------------------------
// Key points (percent of the gait cycle from right initial contact, degrees, our signs). They are
// not a digitised table: they are the values and timings that the sources name for the phases of
// gait (initial contact 0%, end of loading response 12%, end of mid stance 31%, end of terminal
// stance 50%, end of pre-swing / toe-off 62%, end of initial swing 73%, end of mid swing 87%), and,
// where marked "approximate", the extrema of the published mean curves as we read them (about
// +-2 deg and +-3% of the cycle). Between the key points the curve is our periodic cubic spline.
// The numbers were written down from the sources' descriptions as we know them, not re-read from
// the printed books or digitised from their figures while writing this file: before relying on a
// value to better than a few degrees, compare with the source. The test suite also compares the
// ranges with a real OpenSim IK recording from ../shared/data.
// Perry & Burnfield measure the sagittal hip as the thigh against the vertical; with our mean pelvis
// tilt of 0 (the pelvis as in upright standing) those values serve as hip angles.
struct KeyPoint {
  double percent;
  double degrees;
};

// Sagittal hip (+ flexion). Perry J, Burnfield JM, "Gait Analysis:
// Normal and Pathological Function", 2nd ed., SLACK 2010, ch. "Hip": 20 deg flexion at initial
// contact, held through loading response, extending to neutral by the end of mid stance and to
// 20 deg (apparent) extension at the end of terminal stance; 10 deg extension at the end of
// pre-swing; 15 deg flexion at the end of initial swing, peak 25 deg in mid swing, back to about
// 20 deg by the end of terminal swing. Range of motion 45 deg. (12%: 18 deg and 40%: -10 deg are
// ours: "held" and midway.)
const KeyPoint kHipFlexion[] = {{0, 20},  {12, 18},  {31, 0},  {40, -10},
                                {50, -20}, {62, -10}, {73, 15}, {87, 25}};
// Knee flexion. Perry & Burnfield 2010, ch. "Knee": 5 deg at initial contact, 15-20 deg at the
// loading-response peak (18 used, at 15%), extension to about 5 deg in terminal stance (40%), 40 deg
// at the end of pre-swing, peak 60 deg at the end of initial swing, 25 deg at the end of mid swing,
// near full extension (3 deg) late in terminal swing. (50%: 12 deg, approximate, as the knee starts
// to flex with heel rise.)
const KeyPoint kKneeFlexion[] = {{0, 5},   {15, 18}, {40, 5},  {50, 12},
                                 {62, 40}, {73, 60}, {87, 25}, {96, 3}};
// Ankle (+ dorsiflexion). Perry & Burnfield 2010, ch. "Ankle": neutral at initial contact, 5 deg
// plantarflexion in loading response (6%), 5 deg dorsiflexion by the end of mid stance, 10 deg at
// the end of terminal stance (48%), 15 deg plantarflexion at the end of pre-swing, 5 deg
// plantarflexion at the end of initial swing, neutral from mid swing on. (15%: -2 deg, 40%: 8 deg
// and 55%: -3 deg are ours, roughly on the way between the named values, so that the spline keeps
// the published extrema and their timing instead of overshooting them.)
const KeyPoint kAnkleAngle[] = {{0, 0},   {6, -5}, {15, -2}, {31, 5}, {40, 8}, {48, 10},
                                {55, -3}, {62, -15}, {73, -5}, {87, 0}};
// Frontal hip (+ adduction), approximate extrema of the mean curve of Kadaba MP, Ramakrishnan HK,
// Wootten ME, "Measurement of lower extremity kinematics during level walking", J Orthop Res 8(3),
// 383-392, 1990: slight adduction at contact, peak adduction about 8 deg in loading response,
// back to neutral at the end of stance, peak abduction about 6 deg in initial swing.
const KeyPoint kHipAdduction[] = {{0, 2}, {15, 8}, {35, 5}, {50, 0}, {68, -6}, {85, -2}};
// Transverse hip (+ internal rotation), approximate, Kadaba et al. 1990 (the most variable curve
// between subjects and labs): internal rotation in stance (about 5 deg), external rotation peaking
// in initial swing (about 8 deg); total arc about 13 deg.
const KeyPoint kHipRotation[] = {{0, 0}, {20, 5}, {45, 2}, {70, -8}, {90, -3}};
// Subtalar (+ inversion), approximate, Perry & Burnfield 2010, ch. "Ankle-foot complex": slight
// inversion at contact, rapid eversion to about 5 deg in loading response, gradual inversion
// through terminal stance, peak inversion about 5 deg at toe-off, slight inversion in swing.
const KeyPoint kSubtalar[] = {{0, 2}, {12, -5}, {31, -3}, {50, 0}, {62, 5}, {80, 3}};

// Pelvis, phase p in [0, 1) (degrees and amplitudes; our sign conventions, see motion.h):
//   tilt      = 2 cos(4 pi (p - 0.45)): total arc about 4 deg, twice per stride, anterior peaks in
//               terminal stance of each leg (Perry & Burnfield 2010, ch. "Pelvis and trunk").
//   obliquity = -4 cos(2 pi (p - 0.15)): the swing-side pelvis drops about 4 deg in loading
//               response (Saunders, Inman & Eberhart 1953, "pelvic tilt" determinant; Perry 2010).
//   rotation  = 4 cos(2 pi p): the pelvis rotates about 4 deg to each side, the side of the leading
//               leg forward at its initial contact (Saunders et al. 1953, 8 deg total).
constexpr double kPelvisTiltDeg = 2.0;
constexpr double kPelvisObliquityDeg = 4.0;
constexpr double kPelvisRotationDeg = 4.0;

template <size_t N>
PeriodicSpline SplineFromKeyPoints(const KeyPoint (&points)[N]) {
  std::vector<double> knots, values;
  for (const auto& p : points) {
    knots.push_back(p.percent / 100.0);
    values.push_back(p.degrees * kDeg);
  }
  return PeriodicSpline(knots, values);
}

// C1 smoothstep on [0, 1], clamped outside.
double SmoothStep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

double Wrap(double phase) { return phase - std::floor(phase); }

// Portable normal deviates: mt19937_64's output sequence is fixed by the standard, the
// distributions are not, so we do Box-Muller ourselves. Truncated at +-3 standard deviations.
class NormalSource {
 public:
  explicit NormalSource(uint64_t seed) : engine_(seed) {}
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = 0.0;
    while (u1 <= 0.0) u1 = Uniform();
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = std::clamp(r * std::sin(2.0 * M_PI * u2), -3.0, 3.0);
    has_spare_ = true;
    return std::clamp(r * std::cos(2.0 * M_PI * u2), -3.0, 3.0);
  }

 private:
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// A per-cycle random parameter, interpolated between cycle centres (phase c + 0.5) with the C1
// smoothstep, constant before the first centre and after the last.
class CycleParameter {
 public:
  CycleParameter() = default;
  CycleParameter(int num_values, double mean, double sd, NormalSource* normal) {
    values_.resize(num_values);
    for (double& v : values_) v = mean + sd * normal->Next();
  }
  double At(double phase) const {
    const double x = phase - 0.5;
    if (x <= 0.0) return values_.front();
    const int j = static_cast<int>(std::floor(x));
    if (j + 1 >= static_cast<int>(values_.size())) return values_.back();
    return values_[j] + (values_[j + 1] - values_[j]) * SmoothStep(x - j);
  }

 private:
  std::vector<double> values_;
};

void Require(bool ok, const std::string& field, double value, const std::string& rule) {
  if (ok) return;
  std::ostringstream problem;
  problem << "value " << FormatDouble(value) << " is invalid: " << rule;
  ThrowInputError(field, problem.str(), "Fix the option (see model/motion.h for its meaning and default)");
}

Eigen::Matrix3d RotationX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
Eigen::Matrix3d RotationY(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d RotationZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

// Pelvis orientation from our pelvis angles (motion.h): Rz(yaw) * Ry(tilt) * Rx(obliquity).
Eigen::Matrix3d PelvisRotation(double yaw, double tilt, double obliquity) {
  return RotationZ(yaw) * RotationY(tilt) * RotationX(obliquity);
}

// Planar leg segment lengths for a standing hip-joint height.
struct LegSegments {
  double thigh, shank, ankle_height, forefoot;
};

LegSegments SegmentsFor(double pelvis_height) {
  const double h = pelvis_height / kHipHeightRatio;  // equivalent body height
  return {kThighRatio * h, kShankRatio * h, kAnkleHeightRatio * h,
          kForefootLeverFraction * kFootLengthRatio * h};
}

// Applies the joint limits to one frame: clamps, or throws naming the joint, limit and frame.
void ApplyJointLimits(const MotionOptions& options, int frame, double time, JointAngles* angles) {
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& limit = options.joint_limits[j];
    double& a = (*angles)[j];
    if (a >= limit.lower && a <= limit.upper) continue;
    if (options.limit_policy == JointLimitPolicy::kClamp) {
      a = std::clamp(a, limit.lower, limit.upper);
      continue;
    }
    std::ostringstream problem;
    problem << "the generated " << kJointNames[j] << " = " << a / kDeg << " deg at frame " << frame
            << " (t = " << time << " s) leaves its joint limit [" << limit.lower / kDeg << ", "
            << limit.upper / kDeg << "] deg";
    ThrowInputError("motion (" + MotionKindToString(options.kind) + ")", problem.str(),
                    "Lower the amplitude option of this joint, widen motion.joint_limits, or set "
                    "limit_policy: clamp");
  }
}

// ---- Walking ------------------------------------------------------------------------------------

Motion GenerateWalking(const MotionOptions& options) {
  const WalkingOptions& w = options.walking;
  const double cadence = w.cadence > 0.0 ? w.cadence : 120.0 * w.speed / w.stride_length;
  const double stride_time = 120.0 / cadence;
  const double stride_length = w.speed * stride_time;
  const double pelvis_height = options.ResolvedPelvisHeight();
  const LegSegments leg = SegmentsFor(pelvis_height);
  const WalkingAmplitudes& g = w.amplitudes;
  const std::array<double, 6> group = {g.hip_flexion, g.hip_adduction, g.hip_rotation,
                                       g.knee,        g.ankle,         g.subtalar};
  std::array<double, 6> means;
  for (int j = 0; j < 6; ++j) means[j] = NormativeWalkingCurve(j).Mean();

  // Per-stride variation (draw order fixed: stride time, then per side and joint amplitude, offset).
  NormalSource normal(options.random_seed);
  const int num_values = options.num_cycles + 3;
  const CycleParameter stride_factor(num_values, 1.0, w.stride_time_cv, &normal);
  std::array<CycleParameter, kNumJoints> amplitude, offset;
  for (int j = 0; j < kNumJoints; ++j) {
    amplitude[j] = CycleParameter(num_values, 1.0, w.amplitude_cv, &normal);
    offset[j] = CycleParameter(num_values, 0.0, w.offset_sd, &normal);
  }

  auto joint_angles = [&](double phase) {
    JointAngles angles;
    for (int side = 0; side < 2; ++side) {
      const double p = phase + 0.5 * side;  // left = right half a cycle later
      for (int j = 0; j < 6; ++j) {
        const int k = 6 * side + j;
        const double curve = NormativeWalkingCurve(j).Value(p);
        angles[k] = means[j] + amplitude[k].At(p) * group[j] * (curve - means[j]) + offset[k].At(p);
      }
    }
    return angles;
  };
  auto pelvis_angles = [&](double p) {
    const double s = g.pelvis * kDeg;
    return Eigen::Vector3d(s * kPelvisRotationDeg * std::cos(2.0 * M_PI * p),              // yaw
                           s * kPelvisTiltDeg * std::cos(4.0 * M_PI * (p - 0.45)),         // tilt
                           -s * kPelvisObliquityDeg * std::cos(2.0 * M_PI * (p - 0.15)));  // obliquity
  };
  // Vertical extent of a leg (hip centre above the floor with the foot under it), planar model.
  auto leg_extent = [&](double hip_flexion, double knee, double tilt) {
    const double thigh_pitch = hip_flexion - tilt;
    return leg.thigh * std::cos(thigh_pitch) + leg.shank * std::cos(thigh_pitch - knee) + leg.ankle_height;
  };
  // Mean shortening of the longer (stance) leg over the nominal cycle.
  double mean_extent = 0.0;
  constexpr int kMeanSamples = 400;
  for (int i = 0; i < kMeanSamples; ++i) {
    const double p = (i + 0.5) / kMeanSamples;
    const JointAngles a = NormativeWalkingAngles(p);
    const double tilt = pelvis_angles(p)[1];
    const double right = leg_extent(a[kHipFlexionR], a[kKneeAngleR], tilt);
    const double left = leg_extent(a[kHipFlexionL], a[kKneeAngleL], tilt);
    mean_extent += std::max(right, left) / kMeanSamples;
  }
  const double mean_height = pelvis_height - (leg.thigh + leg.shank + leg.ankle_height - mean_extent);

  const Eigen::Vector3d forward(std::cos(options.heading), std::sin(options.heading), 0.0);
  const Eigen::Vector3d left_dir(-forward.y(), forward.x(), 0.0);
  const double dt = 1.0 / options.sample_rate;
  auto phase_rate = [&](double p) { return 1.0 / (stride_time * stride_factor.At(p)); };

  Motion motion;
  motion.sample_rate = options.sample_rate;
  double phase = 0.0;
  constexpr int kSubsteps = 4;
  for (int frame = 0; phase < options.num_cycles; ++frame) {
    const double t = frame * dt;
    LegPose pose;
    pose.angles = joint_angles(phase);
    ApplyJointLimits(options, frame, t, &pose.angles);
    const Eigen::Vector3d pa = pelvis_angles(phase);
    pose.world_from_pelvis.rotation = PelvisRotation(options.heading + pa[0], pa[1], pa[2]);
    const double progression = w.treadmill ? 0.0 : stride_length * phase;
    const double lateral = -0.5 * g.pelvis * w.lateral_excursion * std::cos(2.0 * M_PI * (phase - 0.30));
    const double vertical = 0.5 * g.pelvis * w.vertical_excursion * std::cos(4.0 * M_PI * (phase - 0.30));
    pose.world_from_pelvis.translation = Eigen::Vector3d(options.start_x, options.start_y, mean_height + vertical) +
                                         progression * forward + lateral * left_dir;
    motion.times.push_back(t);
    motion.poses.push_back(pose);
    // Advance the phase by one frame (RK4 on dp/dt = 1 / (T0 f(p))).
    const double h = dt / kSubsteps;
    for (int s = 0; s < kSubsteps; ++s) {
      const double k1 = phase_rate(phase);
      const double k2 = phase_rate(phase + 0.5 * h * k1);
      const double k3 = phase_rate(phase + 0.5 * h * k2);
      const double k4 = phase_rate(phase + h * k3);
      phase += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
    }
  }
  return motion;
}

// ---- Jumping jack -------------------------------------------------------------------------------

Motion GenerateJumpingJack(const MotionOptions& options) {
  const JumpingJackOptions& o = options.jumping_jack;
  const double period = 120.0 / o.jump_rate;
  const double flight = std::sqrt(8.0 * o.jump_height / kGravity);
  const double contact = 0.5 * period - flight;
  const double pelvis_height = options.ResolvedPelvisHeight();
  const LegSegments leg = SegmentsFor(pelvis_height);
  const double alpha = o.hip_abduction;
  const double p_flex = o.ankle_plantarflexion;
  const double k_f = o.flight_knee_flexion, h_f = o.flight_hip_flexion;
  const double share = o.ankle_share;

  // Touchdown heights of the two contacts (0: together, 1: apart), flight take-off speeds.
  auto touchdown_height = [&](double abduction) {
    return std::cos(abduction) * (leg.thigh * std::cos(h_f) + leg.shank * std::cos(k_f - h_f)) +
           leg.ankle_height * std::cos(p_flex) + leg.forefoot * std::sin(p_flex);
  };
  const std::array<double, 2> z = {touchdown_height(0.0), touchdown_height(alpha)};
  const std::array<double, 2> v = {(z[1] - z[0]) / flight + 0.5 * kGravity * flight,   // together -> apart
                                   (z[0] - z[1]) / flight + 0.5 * kGravity * flight};  // apart -> together
  const std::array<double, 2> dip = {v[0] * contact / M_PI, v[1] * contact / M_PI};
  std::array<double, 2> knee_peak;
  for (int k = 0; k < 2; ++k) {
    if (o.knee_flexion > 0.0) {
      knee_peak[k] = o.knee_flexion;
    } else {
      // Bisection on the (decreasing) height of the flat-footed squat at mid contact.
      const double abduction = k == 0 ? 0.0 : alpha;
      const double target = z[k] - dip[k];
      auto height = [&](double knee) {
        return std::cos(abduction) * (leg.thigh * std::cos((1.0 - share) * knee) + leg.shank * std::cos(share * knee)) +
               leg.ankle_height;
      };
      double lo = 0.0, hi = 150.0 * kDeg;
      for (int it = 0; it < 100; ++it) {
        const double mid = 0.5 * (lo + hi);
        (height(mid) > target ? lo : hi) = mid;
      }
      knee_peak[k] = std::max(k_f, 0.5 * (lo + hi));
    }
  }

  NormalSource normal(options.random_seed);
  const int num_values = options.num_cycles + 3;
  // Per side: abduction, rotation, knee, hip, ankle amplitude factors.
  std::array<std::array<CycleParameter, 5>, 2> factor;
  for (auto& side : factor)
    for (auto& f : side) f = CycleParameter(num_values, 1.0, o.amplitude_cv, &normal);

  Motion motion;
  motion.sample_rate = options.sample_rate;
  const double dt = 1.0 / options.sample_rate;
  for (int frame = 0;; ++frame) {
    const double t = frame * dt;
    const double phase = t / period;
    if (phase >= options.num_cycles) break;
    const double tau = (phase - std::floor(phase)) * period;
    // Which part of the cycle: 0 contact together, 1 opening flight, 2 contact apart, 3 closing.
    int part;
    double s;
    if (tau < contact) {
      part = 0, s = tau;
    } else if (tau < 0.5 * period) {
      part = 1, s = tau - contact;
    } else if (tau < 0.5 * period + contact) {
      part = 2, s = tau - 0.5 * period;
    } else {
      part = 3, s = tau - 0.5 * period - contact;
    }
    const double open = part == 0 ? 0.0 : part == 1 ? SmoothStep(s / flight) : part == 2 ? 1.0 : 1.0 - SmoothStep(s / flight);
    const int stance = part == 2 ? 1 : 0;
    const double bump = (part == 0 || part == 2) ? std::pow(std::sin(M_PI * s / contact), 2) : 0.0;

    LegPose pose;
    for (int side = 0; side < 2; ++side) {
      const auto& f = factor[side];
      const double knee_amp = knee_peak[stance] - k_f;
      const double hip_amp = (1.0 - share) * knee_peak[stance] - h_f;
      const double ankle_amp = share * knee_peak[stance] + p_flex;
      const int base = 6 * side;
      pose.angles[base + 0] = h_f + f[3].At(phase) * hip_amp * bump;
      pose.angles[base + 1] = -f[0].At(phase) * alpha * open;
      pose.angles[base + 2] = -f[1].At(phase) * o.hip_external_rotation * open;
      pose.angles[base + 3] = k_f + f[2].At(phase) * knee_amp * bump;
      pose.angles[base + 4] = -p_flex + f[4].At(phase) * ankle_amp * bump;
      pose.angles[base + 5] = 0.0;
    }
    ApplyJointLimits(options, frame, t, &pose.angles);

    double height;
    if (part == 0 || part == 2) {
      height = z[stance] - dip[stance] * std::sin(M_PI * s / contact);
    } else {
      const int from = part == 1 ? 0 : 1;
      height = z[from] + v[from] * s - 0.5 * kGravity * s * s;
    }
    pose.world_from_pelvis.rotation = RotationZ(options.heading);
    pose.world_from_pelvis.translation = Eigen::Vector3d(options.start_x, options.start_y, height);
    motion.times.push_back(t);
    motion.poses.push_back(pose);
  }
  return motion;
}

}  // namespace

// ---- Enums ----------------------------------------------------------------------------------------

namespace {

constexpr EnumName<MotionKind> kMotionKindNames[] = {
    {MotionKind::kWalking, "walking"},
    {MotionKind::kJumpingJack, "jumping_jack"},
};
constexpr EnumName<JointLimitPolicy> kJointLimitPolicyNames[] = {
    {JointLimitPolicy::kReject, "reject"},
    {JointLimitPolicy::kClamp, "clamp"},
};

}  // namespace

std::string MotionKindToString(MotionKind kind) { return EnumToName(kMotionKindNames, kind); }

MotionKind StringToMotionKind(const std::string& text, const std::string& where) {
  return EnumFromName(kMotionKindNames, text, where, "motion kind");
}

std::string JointLimitPolicyToString(JointLimitPolicy policy) { return EnumToName(kJointLimitPolicyNames, policy); }

JointLimitPolicy StringToJointLimitPolicy(const std::string& text, const std::string& where) {
  return EnumFromName(kJointLimitPolicyNames, text, where, "joint limit policy");
}

// ---- Declared fields ------------------------------------------------------------------------------
// Flags only for the fields legtrack-model pose has always had (speed, rate, cycles, seed); the
// others are read from YAML.

void VisitFields(WalkingOptions& w, OptionVisitor& v) {
  v.Field({"speed", "Generated walking: speed, m/s"}, &w.speed);
  v.Field({"cadence", "Steps per minute (0: from the stride length)", kNoFlag}, &w.cadence);
  v.Field({"stride_length", "Stride length, m (0: from the cadence)", kNoFlag}, &w.stride_length);
  v.Field({"treadmill", "Walk on the spot", kNoFlag}, &w.treadmill);
  v.Field({"vertical_excursion", "Peak-to-peak vertical pelvis excursion, m", kNoFlag}, &w.vertical_excursion);
  v.Field({"lateral_excursion", "Peak-to-peak lateral pelvis excursion, m", kNoFlag}, &w.lateral_excursion);
  v.Field({"stride_time_cv", "Stride-time coefficient of variation", kNoFlag}, &w.stride_time_cv);
  v.Field({"amplitude_cv", "Relative SD of each joint's amplitude per stride", kNoFlag}, &w.amplitude_cv);
  v.Field({"offset_sd", "SD of each joint's offset per stride, rad", kNoFlag}, &w.offset_sd);
}

void VisitFields(JumpingJackOptions& j, OptionVisitor& v) {
  v.Field({"jump_rate", "Jumps per minute", kNoFlag}, &j.jump_rate);
  v.Field({"jump_height", "Apex height of a flight, m", kNoFlag}, &j.jump_height);
  v.Field({"hip_abduction", "Hip abduction with the feet apart, rad", kNoFlag}, &j.hip_abduction);
  v.Field({"hip_external_rotation", "External hip rotation with the feet apart, rad", kNoFlag},
          &j.hip_external_rotation);
  v.Field({"knee_flexion", "Peak knee flexion in contact, rad (0: derived)", kNoFlag}, &j.knee_flexion);
  v.Field({"flight_knee_flexion", "Knee flexion in flight, rad", kNoFlag}, &j.flight_knee_flexion);
  v.Field({"flight_hip_flexion", "Hip flexion in flight, rad", kNoFlag}, &j.flight_hip_flexion);
  v.Field({"ankle_plantarflexion", "Ankle plantarflexion in flight, rad", kNoFlag}, &j.ankle_plantarflexion);
  v.Field({"ankle_share", "Fraction of the contact knee flexion taken up by the ankle", kNoFlag}, &j.ankle_share);
  v.Field({"amplitude_cv", "Relative SD of the angle amplitudes per cycle", kNoFlag}, &j.amplitude_cv);
}

void VisitFields(MotionOptions& o, OptionVisitor& v) {
  VisitChoice(v, {"kind", "walking or jumping_jack", kNoFlag}, &o.kind, kMotionKindNames, "motion kind");
  v.Field({"sample_rate", "Generated motion: frame rate, Hz", "--rate"}, &o.sample_rate);
  v.Field({"num_cycles", "Generated motion: number of cycles", "--cycles"}, &o.num_cycles);
  v.Field({"random_seed", "Generated motion: seed of the cycle-to-cycle variation", "--seed"}, &o.random_seed);
  v.Field({"body_height", "Body height for the default pelvis height, m", kNoFlag}, &o.body_height);
  v.Field({"pelvis_height", "Standing height of the pelvis origin, m (0: from the body height)", kNoFlag},
          &o.pelvis_height);
  v.Field({"start_x", "Start of the pelvis, world x, m", kNoFlag}, &o.start_x);
  v.Field({"start_y", "Start of the pelvis, world y, m", kNoFlag}, &o.start_y);
  v.Field({"heading", "Direction of progression about world z from +x, rad", kNoFlag}, &o.heading);
  VisitChoice(v, {"limit_policy", "An angle beyond its joint limit: reject or clamp", kNoFlag}, &o.limit_policy,
              kJointLimitPolicyNames, "joint limit policy");
  v.Section({"walking", "Generated walking", "--"}, [&] { VisitFields(o.walking, v); });
  v.Section({"jumping_jack", "Generated jumping jack", kNoFlag}, [&] { VisitFields(o.jumping_jack, v); });
}

// ---- Motion ---------------------------------------------------------------------------------------

std::vector<JointAngles> Motion::JointAngleRows() const {
  std::vector<JointAngles> rows;
  rows.reserve(poses.size());
  for (const auto& pose : poses) rows.push_back(pose.angles);
  return rows;
}

// ---- Options --------------------------------------------------------------------------------------

double MotionOptions::ResolvedPelvisHeight() const {
  return pelvis_height > 0.0 ? pelvis_height : kHipHeightRatio * body_height;
}

void MotionOptions::Validate() const {
  auto finite = [](double x) { return std::isfinite(x); };
  Require(finite(sample_rate) && sample_rate > 0.0 && sample_rate <= 10000.0, "motion.sample_rate", sample_rate,
          "expected a frame rate in (0, 10000] Hz");
  Require(num_cycles >= 1 && num_cycles <= 100000, "motion.num_cycles", num_cycles, "expected 1 to 100000 cycles");
  Require(finite(body_height) && body_height >= 0.5 && body_height <= 2.5, "motion.body_height", body_height,
          "expected a body height in [0.5, 2.5] m");
  Require(finite(pelvis_height) && pelvis_height >= 0.0 && pelvis_height <= 1.5, "motion.pelvis_height",
          pelvis_height, "expected 0 (derive from body_height) or a height in (0, 1.5] m");
  Require(finite(start_x), "motion.start_x", start_x, "expected a finite position in metres");
  Require(finite(start_y), "motion.start_y", start_y, "expected a finite position in metres");
  Require(finite(heading), "motion.heading", heading, "expected a finite angle in radians");
  for (int j = 0; j < kNumJoints; ++j) {
    const JointLimit& l = joint_limits[j];
    Require(finite(l.lower) && finite(l.upper) && l.lower < l.upper,
            "motion.joint_limits." + std::string(kJointNames[j]), l.upper - l.lower,
            "expected finite limits with lower < upper (the value shown is upper - lower)");
  }

  const WalkingOptions& w = walking;
  Require(finite(w.speed) && w.speed > 0.0 && w.speed <= 3.0, "motion.walking.speed", w.speed,
          "expected a walking speed in (0, 3] m/s");
  Require(finite(w.cadence) && w.cadence >= 0.0 && w.cadence <= 200.0, "motion.walking.cadence", w.cadence,
          "expected 0 (derive from stride_length) or a cadence in (0, 200] steps/min");
  Require(finite(w.stride_length) && w.stride_length >= 0.0 && w.stride_length <= 3.0,
          "motion.walking.stride_length", w.stride_length,
          "expected 0 (derive from cadence) or a stride length in (0, 3] m");
  Require((w.cadence > 0.0) != (w.stride_length > 0.0), "motion.walking.stride_length", w.stride_length,
          "give exactly one of cadence and stride_length (the other is set to 0 and derived from speed)");
  const double cadence = w.cadence > 0.0 ? w.cadence : 120.0 * w.speed / w.stride_length;
  Require(cadence >= 20.0 && cadence <= 200.0, "motion.walking.stride_length", w.stride_length,
          "the cadence derived from speed and stride_length (" + FormatDouble(cadence) +
              " steps/min) is outside [20, 200]");
  const WalkingAmplitudes& a = w.amplitudes;
  const std::pair<const char*, double> groups[] = {
      {"hip_flexion", a.hip_flexion}, {"hip_adduction", a.hip_adduction}, {"hip_rotation", a.hip_rotation},
      {"knee", a.knee},               {"ankle", a.ankle},                 {"subtalar", a.subtalar},
      {"pelvis", a.pelvis}};
  for (const auto& [name, value] : groups) {
    Require(finite(value) && value >= 0.0 && value <= 3.0, std::string("motion.walking.amplitudes.") + name, value,
            "expected an amplitude factor in [0, 3]");
  }
  Require(finite(w.vertical_excursion) && w.vertical_excursion >= 0.0 && w.vertical_excursion <= 0.2,
          "motion.walking.vertical_excursion", w.vertical_excursion, "expected [0, 0.2] m");
  Require(finite(w.lateral_excursion) && w.lateral_excursion >= 0.0 && w.lateral_excursion <= 0.2,
          "motion.walking.lateral_excursion", w.lateral_excursion, "expected [0, 0.2] m");
  Require(finite(w.stride_time_cv) && w.stride_time_cv >= 0.0 && w.stride_time_cv <= 0.2,
          "motion.walking.stride_time_cv", w.stride_time_cv, "expected [0, 0.2]");
  Require(finite(w.amplitude_cv) && w.amplitude_cv >= 0.0 && w.amplitude_cv <= 0.5, "motion.walking.amplitude_cv",
          w.amplitude_cv, "expected [0, 0.5]");
  Require(finite(w.offset_sd) && w.offset_sd >= 0.0 && w.offset_sd <= 0.2, "motion.walking.offset_sd", w.offset_sd,
          "expected [0, 0.2] rad");

  const JumpingJackOptions& j = jumping_jack;
  Require(finite(j.jump_rate) && j.jump_rate > 0.0 && j.jump_rate <= 300.0, "motion.jumping_jack.jump_rate",
          j.jump_rate, "expected (0, 300] jumps/min");
  Require(finite(j.jump_height) && j.jump_height > 0.0 && j.jump_height <= 0.5, "motion.jumping_jack.jump_height",
          j.jump_height, "expected (0, 0.5] m");
  const double flight = std::sqrt(8.0 * j.jump_height / kGravity);
  const double contact = 60.0 / j.jump_rate - flight;
  Require(contact >= 0.1, "motion.jumping_jack.jump_height", j.jump_height,
          "the flight time sqrt(8 h / g) = " + FormatDouble(flight) + " s leaves " + FormatDouble(contact) +
              " s of contact per jump at this jump_rate, below 0.1 s; lower jump_height or jump_rate");
  Require(finite(j.hip_abduction) && j.hip_abduction >= 0.0 && j.hip_abduction <= 60.0 * kDeg,
          "motion.jumping_jack.hip_abduction", j.hip_abduction, "expected [0, 60 deg] in radians");
  Require(finite(j.hip_external_rotation) && std::abs(j.hip_external_rotation) <= 45.0 * kDeg,
          "motion.jumping_jack.hip_external_rotation", j.hip_external_rotation, "expected [-45, 45 deg] in radians");
  Require(finite(j.knee_flexion) && j.knee_flexion >= 0.0 && j.knee_flexion <= 120.0 * kDeg,
          "motion.jumping_jack.knee_flexion", j.knee_flexion, "expected 0 (derived) or (0, 120 deg] in radians");
  Require(finite(j.flight_knee_flexion) && j.flight_knee_flexion >= 0.0 && j.flight_knee_flexion <= 60.0 * kDeg,
          "motion.jumping_jack.flight_knee_flexion", j.flight_knee_flexion, "expected [0, 60 deg] in radians");
  Require(finite(j.flight_hip_flexion) && std::abs(j.flight_hip_flexion) <= 60.0 * kDeg,
          "motion.jumping_jack.flight_hip_flexion", j.flight_hip_flexion, "expected [-60, 60 deg] in radians");
  Require(finite(j.ankle_plantarflexion) && j.ankle_plantarflexion >= 0.0 && j.ankle_plantarflexion <= 50.0 * kDeg,
          "motion.jumping_jack.ankle_plantarflexion", j.ankle_plantarflexion, "expected [0, 50 deg] in radians");
  Require(finite(j.ankle_share) && j.ankle_share >= 0.0 && j.ankle_share <= 1.0, "motion.jumping_jack.ankle_share",
          j.ankle_share, "expected a fraction in [0, 1]");
  Require(finite(j.amplitude_cv) && j.amplitude_cv >= 0.0 && j.amplitude_cv <= 0.5,
          "motion.jumping_jack.amplitude_cv", j.amplitude_cv, "expected [0, 0.5]");
  if (kind == MotionKind::kJumpingJack) {
    // The opening flight must leave the floor upwards although it lands lower (legs apart).
    const LegSegments leg = SegmentsFor(ResolvedPelvisHeight());
    const double drop = (1.0 - std::cos(j.hip_abduction)) *
                        (leg.thigh * std::cos(j.flight_hip_flexion) +
                         leg.shank * std::cos(j.flight_knee_flexion - j.flight_hip_flexion));
    Require(0.5 * kGravity * flight * flight > drop, "motion.jumping_jack.jump_height", j.jump_height,
            "too low for hip_abduction: the legs-apart landing is " + FormatDouble(drop) +
                " m lower, so the opening jump would not rise; raise jump_height or lower hip_abduction");
  }
  // The size of the request, before any of it is allocated: 100000 cycles at 10000 Hz would be a
  // billion frames (hundreds of GB), an out-of-memory failure after minutes.
  const double cycle = kind == MotionKind::kJumpingJack ? 120.0 / j.jump_rate : 120.0 / cadence;
  const double frames = num_cycles * cycle * sample_rate;
  if (frames > kMaxGeneratedFrames) {
    const double megabytes = frames * (sizeof(LegPose) + sizeof(double)) / 1e6;
    ThrowInputError("motion.num_cycles",
                    CountOf(num_cycles, "cycle") + " of " + FormatDouble(std::round(cycle * 1000) / 1000) + " s at " +
                        FormatDouble(sample_rate) + " Hz are " + std::to_string(std::llround(frames)) + " frames (" +
                        std::to_string(std::llround(megabytes)) + " MB of poses, more as meshes); at most " +
                        std::to_string(std::llround(kMaxGeneratedFrames)) + " frames are generated",
                    "Ask for fewer cycles or a lower frame rate");
  }
}

// ---- Front door -----------------------------------------------------------------------------------

Motion GenerateMotion(const MotionOptions& options) {
  options.Validate();
  switch (options.kind) {
    case MotionKind::kWalking:
      return GenerateWalking(options);
    case MotionKind::kJumpingJack:
      return GenerateJumpingJack(options);
  }
  LEGTRACK_CHECK(false) << "unhandled motion kind";
  return {};
}

// ---- Periodic spline ------------------------------------------------------------------------------

PeriodicSpline::PeriodicSpline(std::vector<double> knots, std::vector<double> values)
    : knots_(std::move(knots)), values_(std::move(values)) {
  const int n = static_cast<int>(knots_.size());
  LEGTRACK_CHECK(n >= 3 && values_.size() == knots_.size()) << "a periodic spline needs >= 3 knots and values";
  for (int i = 0; i < n; ++i) {
    LEGTRACK_CHECK(knots_[i] >= 0.0 && knots_[i] < 1.0 && (i == 0 || knots_[i] > knots_[i - 1]))
        << "knots must increase strictly within [0, 1)";
  }
  auto h = [&](int i) {  // length of segment i (from knot i to knot i + 1, wrapping)
    return i == n - 1 ? knots_[0] + 1.0 - knots_[n - 1] : knots_[i + 1] - knots_[i];
  };
  // Cyclic system for the knot second derivatives M:
  //   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}),  d_i = (y_{i+1} - y_i) / h_i.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const int prev = (i + n - 1) % n, next = (i + 1) % n;
    const double hp = h(prev), hi = h(i);
    a(i, prev) += hp;
    a(i, i) += 2.0 * (hp + hi);
    a(i, next) += hi;
    b[i] = 6.0 * ((values_[next] - values_[i]) / hi - (values_[i] - values_[prev]) / hp);
  }
  const Eigen::VectorXd m = a.partialPivLu().solve(b);
  second_.assign(m.data(), m.data() + n);
}

int PeriodicSpline::Segment(double phase, double* local) const {
  const int n = static_cast<int>(knots_.size());
  double p = Wrap(phase);
  if (p < knots_[0]) p += 1.0;
  int i = static_cast<int>(std::upper_bound(knots_.begin(), knots_.end(), p) - knots_.begin()) - 1;
  i = std::clamp(i, 0, n - 1);
  *local = p - knots_[i];
  return i;
}

double PeriodicSpline::Value(double phase) const {
  double u;
  const int i = Segment(phase, &u);
  const int n = static_cast<int>(knots_.size()), j = (i + 1) % n;
  const double h = i == n - 1 ? knots_[0] + 1.0 - knots_[i] : knots_[j] - knots_[i];
  const double r = h - u;
  return second_[i] * r * r * r / (6.0 * h) + second_[j] * u * u * u / (6.0 * h) +
         (values_[i] / h - second_[i] * h / 6.0) * r + (values_[j] / h - second_[j] * h / 6.0) * u;
}

double PeriodicSpline::Derivative(double phase) const {
  double u;
  const int i = Segment(phase, &u);
  const int n = static_cast<int>(knots_.size()), j = (i + 1) % n;
  const double h = i == n - 1 ? knots_[0] + 1.0 - knots_[i] : knots_[j] - knots_[i];
  const double r = h - u;
  return -second_[i] * r * r / (2.0 * h) + second_[j] * u * u / (2.0 * h) - (values_[i] / h - second_[i] * h / 6.0) +
         (values_[j] / h - second_[j] * h / 6.0);
}

double PeriodicSpline::SecondDerivative(double phase) const {
  double u;
  const int i = Segment(phase, &u);
  const int n = static_cast<int>(knots_.size()), j = (i + 1) % n;
  const double h = i == n - 1 ? knots_[0] + 1.0 - knots_[i] : knots_[j] - knots_[i];
  return (second_[i] * (h - u) + second_[j] * u) / h;
}

double PeriodicSpline::Mean() const {
  const int n = static_cast<int>(knots_.size());
  double integral = 0.0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const double h = i == n - 1 ? knots_[0] + 1.0 - knots_[i] : knots_[j] - knots_[i];
    integral += 0.5 * (values_[i] + values_[j]) * h - (second_[i] + second_[j]) * h * h * h / 24.0;
  }
  return integral;  // the period is 1
}

const PeriodicSpline& NormativeWalkingCurve(int leg_joint) {
  LEGTRACK_CHECK(leg_joint >= 0 && leg_joint < 6) << "leg joint " << leg_joint;
  static const std::array<PeriodicSpline, 6> curves = {
      SplineFromKeyPoints(kHipFlexion),  SplineFromKeyPoints(kHipAdduction), SplineFromKeyPoints(kHipRotation),
      SplineFromKeyPoints(kKneeFlexion), SplineFromKeyPoints(kAnkleAngle),   SplineFromKeyPoints(kSubtalar)};
  return curves[leg_joint];
}

JointAngles NormativeWalkingAngles(double phase) {
  JointAngles angles;
  for (int j = 0; j < 6; ++j) {
    angles[j] = NormativeWalkingCurve(j).Value(phase);
    angles[j + 6] = NormativeWalkingCurve(j).Value(phase + 0.5);
  }
  return angles;
}

}  // namespace legtrack
