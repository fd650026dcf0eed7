#include "model/motion.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <tuple>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/data_dir.h"
#include "core/error.h"
#include "core/opensim_storage.h"
#include "core/text.h"
#include "model/motion_io.h"
#include "tests/jacobian_check.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::ErrorOf;
using ::legtrack::test::ExpectJacobianNear;
using ::legtrack::test::NumericJacobian;

using ::testing::AllOf;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr double kDeg = M_PI / 180.0;

// Extremum of a curve over a phase window, in degrees, with its phase.
struct Extremum {
  double degrees;
  double phase;
};
Extremum Find(int leg_joint, double from, double to, bool maximum) {
  Extremum best{maximum ? -1e9 : 1e9, 0.0};
  for (double p = from; p <= to; p += 1e-4) {
    const double v = NormativeWalkingCurve(leg_joint).Value(p) / kDeg;
    if (maximum ? v > best.degrees : v < best.degrees) best = {v, p};
  }
  return best;
}

MotionOptions NoVariation(MotionOptions options = {}) {
  options.walking.stride_time_cv = 0.0;
  options.walking.amplitude_cv = 0.0;
  options.walking.offset_sd = 0.0;
  options.jumping_jack.amplitude_cv = 0.0;
  return options;
}

// ---- Normative curves ---------------------------------------------------------------------------
// Tolerances: 3 deg on the published values and 4% of the cycle on their timing, the accuracy we
// claim for the key points (motion.cc) plus the spline's overshoot between them.

TEST(MotionNormativeWalking, KneeHitsThePublishedKeyValues) {
  const Extremum swing = Find(kKneeAngleR, 0.6, 0.9, true);
  EXPECT_NEAR(swing.degrees, 62.0, 3.0);  // 60-65 deg
  EXPECT_GE(swing.phase, 0.69);
  EXPECT_LE(swing.phase, 0.77);
  const Extremum loading = Find(kKneeAngleR, 0.0, 0.3, true);
  EXPECT_GE(loading.degrees, 15.0);  // stance flexion 15-20 deg
  EXPECT_LE(loading.degrees, 20.0);
  EXPECT_NEAR(loading.phase, 0.15, 0.04);
  EXPECT_NEAR(Find(kKneeAngleR, 0.3, 0.5, false).degrees, 5.0, 3.0);  // terminal stance
  EXPECT_NEAR(NormativeWalkingCurve(kKneeAngleR).Value(0.62) / kDeg, 40.0, 1e-9);  // toe-off
  EXPECT_NEAR(NormativeWalkingCurve(kKneeAngleR).Value(0.0) / kDeg, 5.0, 1e-9);    // contact
}

TEST(MotionNormativeWalking, HipHasTheRangeAndExtremaOfTheSource) {
  const Extremum flexion = Find(kHipFlexionR, 0.6, 1.0, true);
  const Extremum extension = Find(kHipFlexionR, 0.3, 0.7, false);
  EXPECT_NEAR(flexion.degrees, 25.0, 3.0);
  EXPECT_NEAR(flexion.phase, 0.86, 0.04);
  EXPECT_NEAR(extension.degrees, -20.0, 3.0);
  EXPECT_NEAR(extension.phase, 0.50, 0.04);
  const double range = flexion.degrees - extension.degrees;
  EXPECT_GE(range, 40.0);
  EXPECT_LE(range, 48.0);
  EXPECT_NEAR(NormativeWalkingCurve(kHipFlexionR).Value(0.0) / kDeg, 20.0, 1e-9);
}

TEST(MotionNormativeWalking, AnkleHasTheRangesOfTheSource) {
  const Extremum loading = Find(kAnkleAngleR, 0.0, 0.2, false);
  EXPECT_NEAR(loading.degrees, -5.0, 2.0);  // 5 deg plantarflexion in loading response
  EXPECT_LE(loading.phase, 0.12);
  const Extremum dorsi = Find(kAnkleAngleR, 0.3, 0.6, true);
  EXPECT_NEAR(dorsi.degrees, 10.0, 2.0);  // 10 deg dorsiflexion in terminal stance
  EXPECT_NEAR(dorsi.phase, 0.48, 0.04);
  const Extremum plantar = Find(kAnkleAngleR, 0.5, 0.8, false);
  EXPECT_NEAR(plantar.degrees, -15.0, 2.0);  // 15 deg plantarflexion at toe-off
  EXPECT_NEAR(plantar.phase, 0.62, 0.04);
  EXPECT_NEAR(Find(kAnkleAngleR, 0.8, 1.0, true).degrees, 0.0, 2.0);  // about neutral in swing
}

TEST(MotionNormativeWalking, FrontalTransverseAndSubtalarStaySmall) {
  EXPECT_NEAR(Find(kHipAdductionR, 0.0, 0.4, true).degrees, 8.0, 2.0);
  EXPECT_NEAR(Find(kHipAdductionR, 0.5, 0.9, false).degrees, -6.0, 2.0);
  EXPECT_NEAR(Find(kSubtalarAngleR, 0.0, 0.3, false).degrees, -5.0, 2.0);
  for (int j : {kHipRotationR, kSubtalarAngleR}) {
    EXPECT_LT(Find(j, 0.0, 1.0, true).degrees, 10.0);
    EXPECT_GT(Find(j, 0.0, 1.0, false).degrees, -10.0);
  }
}

TEST(MotionNormativeWalking, CurvesArePeriodicWithContinuousValueAndVelocity) {
  for (int j = 0; j < 6; ++j) {
    const PeriodicSpline& curve = NormativeWalkingCurve(j);
    SCOPED_TRACE(kJointNames[j]);
    EXPECT_NEAR(curve.Value(0.0), curve.Value(1.0), 1e-12);
    EXPECT_NEAR(curve.Value(-0.25), curve.Value(0.75), 1e-12);
    // Across the seam and at every point, the one-sided limits of value, velocity and acceleration agree.
    for (double p : {0.0, 0.06, 0.12, 0.15, 0.31, 0.5, 0.62, 0.73, 0.87, 0.96}) {
      const double e = 1e-9;
      EXPECT_NEAR(curve.Value(p - e), curve.Value(p + e), 1e-7);
      EXPECT_NEAR(curve.Derivative(p - e), curve.Derivative(p + e), 1e-5);
      EXPECT_NEAR(curve.SecondDerivative(p - e), curve.SecondDerivative(p + e), 1e-4);
    }
    // The analytic derivative matches finite differences (so "velocity" means what it says).
    const auto value = [&](const Eigen::VectorXd& phase) { return Eigen::VectorXd::Constant(1, curve.Value(phase[0])); };
    for (double p = 0.013; p < 1.0; p += 0.05) {
      ExpectJacobianNear(Eigen::MatrixXd::Constant(1, 1, curve.Derivative(p)),
                         NumericJacobian(value, Eigen::VectorXd::Constant(1, p), Eigen::VectorXd::Constant(1, 1e-6)),
                         "velocity at phase " + std::to_string(p));
    }
  }
}

TEST(MotionNormativeWalking, SplineMeanIsTheIntegral) {
  for (int j = 0; j < 6; ++j) {
    double sum = 0.0;
    constexpr int n = 100000;
    for (int i = 0; i < n; ++i) sum += NormativeWalkingCurve(j).Value((i + 0.5) / n);
    EXPECT_NEAR(NormativeWalkingCurve(j).Mean(), sum / n, 1e-9);
  }
}

// A sanity check of the key points against one real recording: OpenSim's gait2354 reference IK of
// "subject01" walking (../shared/data, read in place). One subject is not a norm, so the tolerances
// are about two between-subject standard deviations of normal gait (knee peak SD ~5 deg).
TEST(MotionNormativeWalking, RangesAgreeWithAReferenceIkRecording) {
  const auto data = SharedDataDir();
  if (!data) GTEST_SKIP() << "shared data not found at " << SharedDataDirSearched();
  const fs::path path =
      *data / "mocap/opensim_subject01_walk/reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot";
  if (!fs::exists(path)) GTEST_SKIP() << path << " not found";
  std::istringstream in(ReadFileToString(path));
  std::string line;
  while (std::getline(in, line) && line.rfind("endheader", 0) != 0) {
  }
  std::getline(in, line);
  std::vector<std::string> names;
  {
    std::istringstream header(line);
    for (std::string n; header >> n;) names.push_back(n);
  }
  std::vector<double> lo(names.size(), 1e9), hi(names.size(), -1e9);
  for (std::vector<double> row; std::getline(in, line); row.clear()) {
    std::istringstream values(line);
    for (double v; values >> v;) row.push_back(v);
    if (row.size() != names.size()) continue;
    for (size_t i = 0; i < row.size(); ++i) lo[i] = std::min(lo[i], row[i]), hi[i] = std::max(hi[i], row[i]);
  }
  auto column = [&](const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    EXPECT_NE(it, names.end()) << name;
    return static_cast<size_t>(it - names.begin());
  };
  auto ours_range = [](int leg_joint) {
    return Find(leg_joint, 0.0, 1.0, true).degrees - Find(leg_joint, 0.0, 1.0, false).degrees;
  };
  const size_t knee = column("knee_angle_r");  // gait2354: flexion negative
  EXPECT_NEAR(Find(kKneeAngleR, 0.0, 1.0, true).degrees, -lo[knee], 12.0);
  for (const auto& [name, joint, tolerance] :
       {std::tuple{"hip_flexion_r", kHipFlexionR, 6.0}, std::tuple{"ankle_angle_r", kAnkleAngleR, 6.0},
        std::tuple{"hip_adduction_r", kHipAdductionR, 5.0}, std::tuple{"hip_rotation_r", kHipRotationR, 8.0}}) {
    const size_t c = column(name);
    EXPECT_NEAR(ours_range(joint), hi[c] - lo[c], tolerance) << name;
  }
  // Pelvis: arcs of tilt, obliquity (list) and rotation.
  EXPECT_NEAR(2 * 2.0, hi[column("pelvis_tilt")] - lo[column("pelvis_tilt")], 3.0);
  EXPECT_NEAR(2 * 4.0, hi[column("pelvis_list")] - lo[column("pelvis_list")], 3.0);
  EXPECT_NEAR(2 * 4.0, hi[column("pelvis_rotation")] - lo[column("pelvis_rotation")], 3.0);
}

// ---- Generated walking --------------------------------------------------------------------------

TEST(MotionWalking, DefaultOptionsValidateAndGenerate) {
  const MotionOptions options;
  EXPECT_NO_THROW(options.Validate());
  const Motion motion = GenerateMotion(options);
  ASSERT_GT(motion.NumFrames(), 200u);
  EXPECT_EQ(motion.times.size(), motion.NumFrames());
  EXPECT_DOUBLE_EQ(motion.sample_rate, 60.0);
  EXPECT_DOUBLE_EQ(motion.times[1] - motion.times[0], 1.0 / 60.0);
  // Four strides at 113 steps/min: 4 * 120 / 113 s.
  EXPECT_NEAR(motion.times.back(), 4 * 120.0 / 113.0, 0.1);
}

TEST(MotionWalking, LeftLegIsTheRightLegHalfACycleLater) {
  MotionOptions options = NoVariation();
  options.walking.cadence = 120.0;  // 1 s strides: half a cycle is 30 frames at 60 Hz
  const Motion motion = GenerateMotion(options);
  for (size_t i = 0; i + 30 < motion.NumFrames(); ++i) {
    for (int j = 0; j < 6; ++j) {
      ASSERT_NEAR(motion.poses[i].angles[6 + j], motion.poses[i + 30].angles[j], 1e-9) << kJointNames[j] << " frame " << i;
    }
  }
  // And on the curves themselves.
  for (double p = 0.0; p < 1.0; p += 0.01) {
    const JointAngles a = NormativeWalkingAngles(p), b = NormativeWalkingAngles(p + 0.5);
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(a[6 + j], b[j], 1e-12);
  }
}

TEST(MotionWalking, WithoutVariationEveryStrideRepeatsTheNormativeCurves) {
  MotionOptions options = NoVariation();
  options.walking.cadence = 120.0;
  const Motion motion = GenerateMotion(options);
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    const double phase = motion.times[i];  // 1 s strides
    const JointAngles expected = NormativeWalkingAngles(phase);
    ASSERT_LT((motion.poses[i].angles - expected).cwiseAbs().maxCoeff(), 1e-9) << "frame " << i;
  }
}

// Largest second difference of any joint angle between frames, radians.
double MaxSecondDifference(const Motion& motion) {
  double worst = 0.0;
  for (size_t i = 1; i + 1 < motion.NumFrames(); ++i) {
    const JointAngles d2 = motion.poses[i + 1].angles - 2 * motion.poses[i].angles + motion.poses[i - 1].angles;
    worst = std::max(worst, d2.cwiseAbs().maxCoeff());
  }
  return worst;
}

TEST(MotionWalking, VariationKeepsTheMotionSmoothAcrossStrides) {
  MotionOptions varied;
  varied.num_cycles = 12;
  varied.walking.stride_time_cv = 0.05;
  varied.walking.amplitude_cv = 0.1;
  varied.walking.offset_sd = 2 * kDeg;
  const double nominal = MaxSecondDifference(GenerateMotion(NoVariation(varied)));
  // Velocity jumps at stride seams would show up as second differences of order velocity * dt.
  EXPECT_LT(MaxSecondDifference(GenerateMotion(varied)), 1.5 * nominal);
}

TEST(MotionWalking, SameSeedSameMotionOtherSeedOtherCycles) {
  MotionOptions options;
  options.num_cycles = 6;
  const Motion a = GenerateMotion(options);
  const Motion b = GenerateMotion(options);
  ASSERT_EQ(a.NumFrames(), b.NumFrames());
  for (size_t i = 0; i < a.NumFrames(); ++i) {
    ASSERT_EQ(a.times[i], b.times[i]);
    ASSERT_EQ(a.poses[i].ToParameters(), b.poses[i].ToParameters()) << "frame " << i;
  }
  options.random_seed = 2;
  const Motion c = GenerateMotion(options);
  double difference = 0.0;
  for (size_t i = 0; i < std::min(a.NumFrames(), c.NumFrames()); ++i) {
    difference = std::max(difference, (a.poses[i].angles - c.poses[i].angles).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(difference, 1.0 * kDeg);

  // Within one motion the strides differ: peak swing knee flexion per window of one nominal stride
  // (the swing peak sits mid-window, so stride-time variation does not move it across windows).
  std::vector<double> peaks;
  const double stride = 120.0 / options.walking.cadence;
  double window_start = 0.0, peak = 0.0;
  for (size_t i = 0; i < a.NumFrames(); ++i) {
    if (a.times[i] >= window_start + stride) {
      peaks.push_back(peak);
      peak = 0.0;
      window_start += stride;
    }
    peak = std::max(peak, a.poses[i].angles[kKneeAngleR]);
  }
  ASSERT_GE(peaks.size(), 4u);
  const auto [lo, hi] = std::minmax_element(peaks.begin(), peaks.end());
  EXPECT_GT(*hi - *lo, 0.2 * kDeg);
}

TEST(MotionWalking, PelvisProgressesOscillatesAndStaysNearTheStandingHeight) {
  MotionOptions options = NoVariation();
  options.walking.cadence = 120.0;
  options.num_cycles = 2;
  const Motion motion = GenerateMotion(options);
  const double stride_length = options.walking.speed * 1.0;
  const LegPose& last = motion.poses.back();
  EXPECT_NEAR(last.world_from_pelvis.translation.x(), stride_length * motion.times.back(), 1e-9);
  // Vertical: two maxima per stride (mid stance of each leg), near 30% and 80% of the cycle.
  std::vector<double> maxima;
  for (size_t i = 1; i + 1 < 60; ++i) {
    const double z0 = motion.poses[i - 1].world_from_pelvis.translation.z();
    const double z1 = motion.poses[i].world_from_pelvis.translation.z();
    const double z2 = motion.poses[i + 1].world_from_pelvis.translation.z();
    if (z1 > z0 && z1 >= z2) maxima.push_back(motion.times[i]);
  }
  ASSERT_EQ(maxima.size(), 2u);
  EXPECT_NEAR(maxima[0], 0.30, 0.02);
  EXPECT_NEAR(maxima[1], 0.80, 0.02);
  double zmin = 1e9, zmax = -1e9;
  for (const auto& pose : motion.poses) {
    zmin = std::min(zmin, pose.world_from_pelvis.translation.z());
    zmax = std::max(zmax, pose.world_from_pelvis.translation.z());
  }
  EXPECT_NEAR(zmax - zmin, options.walking.vertical_excursion, 1e-3);
  const double standing = 0.530 * 1.70;
  EXPECT_LT(zmax, standing);          // the walking leg is never longer than the standing leg
  EXPECT_GT(zmin, standing - 0.08);   // but only a few centimetres shorter

  // Pelvis rotation of about 4 deg to each side, right side forward at right heel strike.
  const Eigen::Vector3d x_axis = motion.poses[0].world_from_pelvis.rotation.col(0);
  EXPECT_NEAR(std::atan2(x_axis.y(), x_axis.x()), 4.0 * kDeg, 0.5 * kDeg);

  options.walking.treadmill = true;
  const Motion treadmill = GenerateMotion(options);
  for (const auto& pose : treadmill.poses) EXPECT_EQ(pose.world_from_pelvis.translation.x(), 0.0);
}

TEST(MotionWalking, StrideLengthCanReplaceCadence) {
  MotionOptions options = NoVariation();
  options.walking.cadence = 0.0;
  options.walking.stride_length = 1.2;
  options.walking.speed = 1.2;  // 1 s strides
  const Motion motion = GenerateMotion(options);
  EXPECT_NEAR(motion.times.back(), 4.0, 1.5 / 60.0);
  EXPECT_NEAR(motion.poses.back().world_from_pelvis.translation.x(), 1.2 * motion.times.back(), 1e-9);
}

TEST(MotionWalking, JointLimitsAreRespectedOverManyRandomOptionSets) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> amp(0.0, 2.5), unit(0.0, 1.0);
  int rejected = 0;
  for (int trial = 0; trial < 60; ++trial) {
    MotionOptions options;
    options.kind = trial % 3 == 0 ? MotionKind::kJumpingJack : MotionKind::kWalking;
    options.num_cycles = 2;
    options.random_seed = trial;
    options.walking.speed = 0.5 + 1.5 * unit(rng);
    options.walking.cadence = 80 + 60 * unit(rng);
    options.walking.amplitudes = {amp(rng), amp(rng), amp(rng), amp(rng), amp(rng), amp(rng), amp(rng)};
    options.walking.amplitude_cv = 0.2 * unit(rng);
    options.walking.offset_sd = 3 * kDeg * unit(rng);
    options.jumping_jack.hip_abduction = 50 * kDeg * unit(rng);
    options.jumping_jack.jump_height = 0.1 + 0.1 * unit(rng);
    options.jumping_jack.jump_rate = 80 + 40 * unit(rng);
    options.jumping_jack.amplitude_cv = 0.3 * unit(rng);
    options.limit_policy = trial % 2 ? JointLimitPolicy::kClamp : JointLimitPolicy::kReject;
    Motion motion;
    try {
      motion = GenerateMotion(options);
    } catch (const InputError& e) {
      ASSERT_EQ(options.limit_policy, JointLimitPolicy::kReject) << e.what();
      EXPECT_THAT(std::string(e.what()), HasSubstr("leaves its joint limit"));
      ++rejected;
      continue;
    }
    for (const auto& pose : motion.poses) {
      for (int j = 0; j < kNumJoints; ++j) {
        ASSERT_GE(pose.angles[j], options.joint_limits[j].lower) << kJointNames[j];
        ASSERT_LE(pose.angles[j], options.joint_limits[j].upper) << kJointNames[j];
      }
    }
  }
  EXPECT_GT(rejected, 0);  // the random amplitudes do reach the limits
}

TEST(MotionWalking, AnAmplitudeBeyondTheLimitIsRejectedNamingJointAndLimit) {
  MotionOptions options;
  options.walking.amplitudes.hip_flexion = 2.0;  // extension beyond the 30 deg AAOS limit
  const std::string error = ErrorOf([&] { GenerateMotion(options); });
  EXPECT_THAT(error, HasSubstr("hip_flexion_"));
  EXPECT_THAT(error, HasSubstr("[-30, 120] deg"));
  options.limit_policy = JointLimitPolicy::kClamp;
  const Motion clamped = GenerateMotion(options);
  double lowest = 0.0;
  for (const auto& pose : clamped.poses) lowest = std::min(lowest, pose.angles[kHipFlexionR]);
  EXPECT_DOUBLE_EQ(lowest, -30 * kDeg);
}

TEST(MotionOptions, InvalidFieldsAreNamed) {
  MotionOptions options;
  options.walking.speed = -1.0;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("motion.walking.speed"));
  options = {};
  options.walking.stride_length = 1.4;  // cadence is also set
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("exactly one of cadence and stride_length"));
  options = {};
  options.sample_rate = 0.0;
  EXPECT_THAT(ErrorOf([&] { GenerateMotion(options); }), HasSubstr("motion.sample_rate"));
  options = {};
  options.kind = MotionKind::kJumpingJack;
  options.jumping_jack.jump_height = 0.4;  // flight longer than half the cycle at 120 jumps/min
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("motion.jumping_jack.jump_height"));
  options.jumping_jack.jump_height = 0.005;
  options.jumping_jack.hip_abduction = 45 * kDeg;
  EXPECT_THAT(ErrorOf([&] { options.Validate(); }), HasSubstr("too low for hip_abduction"));
}

// A request of a billion frames is refused up front with what it would cost, not after minutes of
// allocation ending in bad_alloc.
TEST(MotionOptions, AHugeRequestIsRefusedWithItsCost) {
  MotionOptions options;
  options.num_cycles = 100000;
  options.sample_rate = 10000.0;
  const std::string error = ErrorOf([&] { GenerateMotion(options); });
  EXPECT_THAT(error, HasSubstr("motion.num_cycles: 100000 cycles of 1.062 s at 10000 Hz are 1061946903 frames ("));
  EXPECT_THAT(error, HasSubstr("MB of poses"));
  EXPECT_THAT(error, HasSubstr("at most 1000000 frames are generated"));
  options.num_cycles = 100;
  options.sample_rate = 60.0;
  EXPECT_EQ(ErrorOf([&] { options.Validate(); }), "(no error)");
}

TEST(MotionEnums, RoundTripThroughStrings) {
  for (MotionKind kind : {MotionKind::kWalking, MotionKind::kJumpingJack}) {
    EXPECT_EQ(StringToMotionKind(MotionKindToString(kind)), kind);
  }
  EXPECT_EQ(MotionKindToString(MotionKind::kJumpingJack), "jumping_jack");
  EXPECT_THAT(ErrorOf([] { StringToMotionKind("running"); }), HasSubstr("walking, jumping_jack"));
  for (JointLimitPolicy p : {JointLimitPolicy::kReject, JointLimitPolicy::kClamp}) {
    EXPECT_EQ(StringToJointLimitPolicy(JointLimitPolicyToString(p)), p);
  }
  EXPECT_THAT(ErrorOf([] { StringToJointLimitPolicy("ignore"); }), HasSubstr("reject, clamp"));
}

// ---- Jumping jack -------------------------------------------------------------------------------

struct JackTiming {
  double period, flight, contact;
};
JackTiming TimingOf(const JumpingJackOptions& o) {
  const double period = 120.0 / o.jump_rate;
  const double flight = std::sqrt(8.0 * o.jump_height / 9.80665);
  return {period, flight, 0.5 * period - flight};
}

// Frame nearest to a time.
size_t FrameAt(const Motion& motion, double t) {
  return static_cast<size_t>(std::lround(t * motion.sample_rate));
}

TEST(MotionJumpingJack, FeetApartAtTheTopAndPelvisAboveStandingInFlight) {
  MotionOptions options = NoVariation();
  options.kind = MotionKind::kJumpingJack;
  options.sample_rate = 600.0;
  const Motion motion = GenerateMotion(options);
  const JackTiming t = TimingOf(options.jumping_jack);
  const double standing = options.ResolvedPelvisHeight();
  for (int cycle = 0; cycle < options.num_cycles; ++cycle) {
    const double start = cycle * t.period;
    // Apex of the opening flight: legs half open, pelvis at its highest.
    const LegPose& apex = motion.poses[FrameAt(motion, start + t.contact + 0.5 * t.flight)];
    EXPECT_LT(apex.angles[kHipAdductionR], -5 * kDeg);
    EXPECT_LT(apex.angles[kHipAdductionL], -5 * kDeg);
    EXPECT_GT(apex.world_from_pelvis.translation.z(), standing + 0.02);
    EXPECT_LT(apex.angles[kAnkleAngleR], -15 * kDeg);  // toes pointed in flight
    // Landed apart (mid contact): fully abducted, knees and hips flexed, feet flat.
    const LegPose& apart = motion.poses[FrameAt(motion, start + 0.5 * t.period + 0.5 * t.contact)];
    EXPECT_NEAR(apart.angles[kHipAdductionR], -options.jumping_jack.hip_abduction, 1e-9);
    EXPECT_NEAR(apart.angles[kHipAdductionL], -options.jumping_jack.hip_abduction, 1e-9);
    EXPECT_GT(apart.angles[kKneeAngleR], 30 * kDeg);
    EXPECT_NEAR(apart.angles[kHipFlexionR], 0.6 * apart.angles[kKneeAngleR], 1e-3);  // frame ~ mid contact
    EXPECT_NEAR(apart.angles[kAnkleAngleR], 0.4 * apart.angles[kKneeAngleR], 1e-3);
    // Together: legs closed.
    const LegPose& together = motion.poses[FrameAt(motion, start + 0.5 * t.contact)];
    EXPECT_NEAR(together.angles[kHipAdductionR], 0.0, 1e-12);
    EXPECT_GT(together.angles[kKneeAngleR], 15 * kDeg);  // both landings bend the knees
  }
}

TEST(MotionJumpingJack, PelvisIsBallisticInFlightAndSmoothAtTouchdown) {
  MotionOptions options = NoVariation();
  options.kind = MotionKind::kJumpingJack;
  options.sample_rate = 1000.0;
  options.num_cycles = 2;
  const Motion motion = GenerateMotion(options);
  const JackTiming t = TimingOf(options.jumping_jack);
  const double dt = 1.0 / options.sample_rate;
  auto z = [&](size_t i) { return motion.poses[i].world_from_pelvis.translation.z(); };
  // Inside the opening flight, the second difference is -g dt^2.
  const size_t mid = FrameAt(motion, t.contact + 0.5 * t.flight);
  EXPECT_NEAR((z(mid + 1) - 2 * z(mid) + z(mid - 1)) / (dt * dt), -9.80665, 1e-4);
  // Velocity is continuous everywhere (no jump of order v at touchdown / take-off): second
  // differences stay within the largest acceleration of the motion times dt^2 (plus rounding).
  double max_accel = 0.0;
  for (size_t i = 1; i + 1 < motion.NumFrames(); ++i) {
    max_accel = std::max(max_accel, std::abs(z(i + 1) - 2 * z(i) + z(i - 1)) / (dt * dt));
  }
  EXPECT_LT(max_accel, 60.0);  // a velocity jump of 1 m/s would show as 1000 m/s^2 here
  // Joint angles are C1 too.
  EXPECT_LT(MaxSecondDifference(motion), 1e-3);
}

TEST(MotionJumpingJack, VariationChangesCyclesButNotWithTheSameSeed) {
  MotionOptions options;
  options.kind = MotionKind::kJumpingJack;
  options.num_cycles = 4;
  const Motion a = GenerateMotion(options), b = GenerateMotion(options);
  for (size_t i = 0; i < a.NumFrames(); ++i) ASSERT_EQ(a.poses[i].ToParameters(), b.poses[i].ToParameters());
  const size_t per_cycle = 60;  // 1 s cycles at 60 Hz
  double difference = 0.0;
  for (size_t i = 0; i < per_cycle; ++i) {
    difference = std::max(difference, (a.poses[i + per_cycle].angles - a.poses[i + 2 * per_cycle].angles).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(difference, 0.2 * kDeg);
}

// ---- Files --------------------------------------------------------------------------------------

TEST(MotionCsv, RoundTripIsExact) {
  const fs::path dir = TempDir("csv_roundtrip");
  MotionOptions options;
  options.num_cycles = 2;
  Motion motion = GenerateMotion(options);
  motion.first_frame = 17;
  WriteMotionCsv(dir / "angles.csv", motion);
  const Motion back = ReadMotionCsv(dir / "angles.csv");
  ASSERT_EQ(back.NumFrames(), motion.NumFrames());
  EXPECT_EQ(back.first_frame, 17);
  EXPECT_NEAR(back.sample_rate, 60.0, 1e-9);
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    ASSERT_EQ(back.times[i], motion.times[i]);
    ASSERT_EQ(back.poses[i].angles, motion.poses[i].angles);
    ASSERT_EQ(back.poses[i].world_from_pelvis.translation, motion.poses[i].world_from_pelvis.translation);
    // The rotation matrix goes through its rotation vector: equal to rounding.
    ASSERT_LT((back.poses[i].world_from_pelvis.rotation - motion.poses[i].world_from_pelvis.rotation).cwiseAbs().maxCoeff(),
              1e-15);
  }
  // Header in the documented order.
  std::ifstream in(dir / "angles.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("frame,time,pelvis_tx,pelvis_ty,pelvis_tz,pelvis_rx,pelvis_ry,pelvis_rz,hip_flexion_r,", 0), 0u);
  EXPECT_THAT(header, HasSubstr("subtalar_angle_l"));
}

// Writes the default motion's CSV with one edit applied to the text, returns the path.
fs::path EditedCsv(const std::string& name, const std::function<std::string(std::string)>& edit) {
  const fs::path dir = TempDir(name);
  MotionOptions options;
  options.num_cycles = 1;
  WriteMotionCsv(dir / "angles.csv", GenerateMotion(options));
  const std::string text = edit(ReadFileToString(dir / "angles.csv"));
  WriteFileAtomically(dir / "bad.csv", text);
  return dir / "bad.csv";
}

// Splits text into lines (without the newline).
std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}
// The lines, each ending in a newline.
std::string JoinLines(const std::vector<std::string>& lines) { return Join(lines, "\n") + "\n"; }
// Replaces field `column` (0-based) of line `line` (0-based).
std::string SetField(const std::string& text, int line, int column, const std::string& value) {
  auto lines = Lines(text);
  std::vector<std::string> fields;
  std::istringstream in(lines[line]);
  for (std::string f; std::getline(in, f, ',');) fields.push_back(f);
  fields[column] = value;
  lines[line] = Join(fields, ",");
  return JoinLines(lines);
}

TEST(MotionCsv, MissingJointColumnsAreNamedWithTheFile) {
  const fs::path path = EditedCsv("missing", [](std::string text) {
    auto lines = Lines(text);
    for (auto& line : lines) {  // drop the last two columns (ankle_angle_l is before subtalar_angle_l)
      line = line.substr(0, line.rfind(','));
      line = line.substr(0, line.rfind(','));
    }
    return JoinLines(lines);
  });
  const std::string error = ErrorOf([&] { ReadMotionCsv(path); });
  EXPECT_THAT(error, HasSubstr(path.string()));
  EXPECT_THAT(error, HasSubstr("ankle_angle_l, subtalar_angle_l"));
}

TEST(MotionCsv, NanIsRejectedWithFileLineAndColumn) {
  const fs::path path = EditedCsv("nan", [](std::string text) { return SetField(text, 2, 11, "nan"); });
  const std::string error = ErrorOf([&] { ReadMotionCsv(path); });
  EXPECT_THAT(error, HasSubstr(path.string() + " line 3"));
  EXPECT_THAT(error, HasSubstr("knee_angle_r"));
}

TEST(MotionCsv, NonIncreasingTimeIsRejectedWithFileLineAndColumn) {
  const fs::path path = EditedCsv("time", [](std::string text) { return SetField(text, 4, 1, "0.01"); });
  const std::string error = ErrorOf([&] { ReadMotionCsv(path); });
  EXPECT_THAT(error, HasSubstr(path.string() + " line 5, column 'time'"));
  EXPECT_THAT(error, HasSubstr("does not increase"));
}

TEST(MotionCsv, WrongFrameNumberingIsRejected) {
  const fs::path skipped = EditedCsv("frame", [](std::string text) { return SetField(text, 3, 0, "5"); });
  EXPECT_THAT(ErrorOf([&] { ReadMotionCsv(skipped); }), HasSubstr(skipped.string() + " line 4, column 'frame'"));
  const fs::path fractional = EditedCsv("frame2", [](std::string text) { return SetField(text, 1, 0, "0.5"); });
  EXPECT_THAT(ErrorOf([&] { ReadMotionCsv(fractional); }), HasSubstr("is not an integer"));
}

// Angles in degrees where radians are expected, and values such as 1e300, are named with the value
// and the likely cause instead of being posed.
TEST(MotionCsv, ImplausibleAnglesAndPositionsAreNamedWithTheLikelyCause) {
  const fs::path degrees = EditedCsv("degrees", [](std::string text) { return SetField(text, 2, 8, "75.3"); });
  const std::string error = ErrorOf([&] { ReadMotionCsv(degrees); });
  EXPECT_THAT(error, HasSubstr(degrees.string() + " line 3, column 'hip_flexion_r': hip_flexion_r reaches 75.3: that is "
                               "4,314 degrees read as radians"));
  EXPECT_THAT(error, HasSubstr("probably in degrees: convert it to radians"));
  const fs::path huge = EditedCsv("huge", [](std::string text) { return SetField(text, 1, 11, "1e300"); });
  EXPECT_THAT(ErrorOf([&] { ReadMotionCsv(huge); }),
              HasSubstr(huge.string() + " line 2, column 'knee_angle_r': knee_angle_r reaches 1e+300"));
  const fs::path far = EditedCsv("far", [](std::string text) { return SetField(text, 1, 2, "1e300"); });
  EXPECT_THAT(ErrorOf([&] { ReadMotionCsv(far); }), HasSubstr(far.string() + " line 2, column 'pelvis_tx': pelvis_tx is 1e+300 m"));
  const fs::path turned = EditedCsv("turned", [](std::string text) { return SetField(text, 1, 7, "90"); });
  EXPECT_THAT(ErrorOf([&] { ReadMotionCsv(turned); }), HasSubstr("column 'pelvis_rz': pelvis_rz is 90, beyond a whole turn"));
}

TEST(MotionOpenSimPelvis, AxesMapAsDocumented) {
  auto coordinates = [](const Eigen::Vector3d& rotation_vector) {
    return OpenSimPelvisFromWorld(Rigid3d::FromRotationVector(rotation_vector, Eigen::Vector3d(1, 2, 3)));
  };
  const double a = 10 * kDeg;
  const OpenSimPelvis tilt = coordinates({0, a, 0});  // our anterior tilt: about pelvis y (left)
  EXPECT_NEAR(tilt.tilt, -a, 1e-12);
  EXPECT_NEAR(tilt.list, 0, 1e-12);
  EXPECT_NEAR(tilt.rotation, 0, 1e-12);
  const OpenSimPelvis list = coordinates({a, 0, 0});  // left side up: about pelvis x (anterior)
  EXPECT_NEAR(list.list, a, 1e-12);
  const OpenSimPelvis yaw = coordinates({0, 0, a});  // about world z (up)
  EXPECT_NEAR(yaw.rotation, a, 1e-12);
  // Translation: (x, y, z) -> (X, Y, Z) = (x, z, -y).
  EXPECT_DOUBLE_EQ(yaw.tx, 1.0);
  EXPECT_DOUBLE_EQ(yaw.ty, 3.0);
  EXPECT_DOUBLE_EQ(yaw.tz, -2.0);
}

TEST(MotionOpenSimPelvis, RandomRotationsAreReconstructed) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (int i = 0; i < 200; ++i) {
    const Rigid3d pose = Rigid3d::FromRotationVector({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)});
    const Rigid3d back = WorldFromPelvisFromOpenSim(OpenSimPelvisFromWorld(pose));
    ASSERT_LT((back.rotation - pose.rotation).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_LT((back.translation - pose.translation).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(MotionMot, WrittenInDegreesAndRereadWithThePelvisReconstructed) {
  const fs::path dir = TempDir("mot");
  MotionOptions options;
  options.num_cycles = 1;
  options.heading = 0.7;  // a rotation that is not near identity
  const Motion motion = GenerateMotion(options);
  WriteMotionMot(dir / "walk.mot", motion, "walk");

  // Reread with a minimal Storage parser (the project's reader lives in core/).
  const auto lines = Lines(ReadFileToString(dir / "walk.mot"));
  ASSERT_GT(lines.size(), 8u);
  EXPECT_EQ(lines[0], "walk");
  EXPECT_EQ(lines[1], "version=1");
  EXPECT_EQ(lines[2], "nRows=" + std::to_string(motion.NumFrames()));
  EXPECT_EQ(lines[3], "nColumns=19");
  EXPECT_EQ(lines[4], "inDegrees=yes");
  size_t row = 0;
  while (row < lines.size() && lines[row] != "endheader") ++row;
  ASSERT_LT(row, lines.size());
  std::vector<std::string> names;
  {
    std::istringstream in(lines[++row]);
    for (std::string n; std::getline(in, n, '\t');) names.push_back(n);
  }
  ASSERT_EQ(names.size(), 19u);
  EXPECT_EQ(names[0], "time");
  EXPECT_EQ(names[1], "pelvis_tilt");
  EXPECT_EQ(names[2], "pelvis_list");
  EXPECT_EQ(names[3], "pelvis_rotation");
  EXPECT_EQ(names[6], "pelvis_tz");
  for (int j = 0; j < kNumJoints; ++j) EXPECT_EQ(names[7 + j], kJointNames[j]);
  ASSERT_EQ(lines.size() - row - 1, motion.NumFrames());
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    std::istringstream in(lines[row + 1 + i]);
    std::vector<double> v;
    for (double x; in >> x;) v.push_back(x);
    ASSERT_EQ(v.size(), 19u);
    EXPECT_EQ(v[0], motion.times[i]);
    for (int j = 0; j < kNumJoints; ++j) ASSERT_NEAR(v[7 + j] * kDeg, motion.poses[i].angles[j], 1e-14);
    // Rebuild the rotation as OpenSim does (Z, X, Y body-fixed) and map back to our world.
    const Eigen::Matrix3d r_opensim = (Eigen::AngleAxisd(v[1] * kDeg, Eigen::Vector3d::UnitZ()) *
                                       Eigen::AngleAxisd(v[2] * kDeg, Eigen::Vector3d::UnitX()) *
                                       Eigen::AngleAxisd(v[3] * kDeg, Eigen::Vector3d::UnitY()))
                                          .toRotationMatrix();
    const Eigen::Matrix3d c = OpenSimFromWorld();
    ASSERT_LT((c.transpose() * r_opensim * c - motion.poses[i].world_from_pelvis.rotation).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::Vector3d& t = motion.poses[i].world_from_pelvis.translation;
    EXPECT_EQ(v[4], t.x());
    EXPECT_EQ(v[5], t.z());  // OpenSim's Y is up
    EXPECT_EQ(v[6], -t.y());
  }
  // Knee flexion is written positive (our sign), in degrees.
  double max_knee = 0.0;
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    std::istringstream in(lines[row + 1 + i]);
    std::vector<double> v;
    for (double x; in >> x;) v.push_back(x);
    max_knee = std::max(max_knee, v[7 + kKneeAngleR]);
  }
  EXPECT_GT(max_knee, 50.0);
}

TEST(MotionMot, ReadMotionMotIsTheInverseOfWriteMotionMot) {
  const fs::path dir = TempDir("mot_read");
  MotionOptions options;
  options.num_cycles = 1;
  options.heading = 0.7;
  const Motion motion = GenerateMotion(options);
  WriteMotionMot(dir / "walk.mot", motion, "walk", {"lumbar_extension"},
                 std::vector<std::vector<double>>(motion.NumFrames(), std::vector<double>{0.1}));
  const Motion back = ReadMotionMot(dir / "walk.mot");
  ASSERT_EQ(back.NumFrames(), motion.NumFrames());
  EXPECT_NEAR(back.sample_rate, motion.sample_rate, 1e-6);
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    ASSERT_NEAR(back.times[i], motion.times[i], 1e-12);
    ASSERT_LT((back.poses[i].angles - motion.poses[i].angles).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_LT((back.poses[i].world_from_pelvis.rotation - motion.poses[i].world_from_pelvis.rotation).cwiseAbs().maxCoeff(),
              1e-12);
    ASSERT_LT((back.poses[i].world_from_pelvis.translation - motion.poses[i].world_from_pelvis.translation).norm(), 1e-12);
  }
}

TEST(MotionMot, ReadMotionMotRefusesAnotherProgramsMotAndNamesMissingColumns) {
  const fs::path dir = TempDir("mot_refused");
  const std::string table = "time\tpelvis_tilt\thip_flexion_r\n0\t1\t2\n0.01\t1\t2\n";
  WriteFileAtomically(dir / "opensim.mot", "Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nendheader\n" + table);
  EXPECT_THAT(ErrorOf([&] { ReadMotionMot(dir / "opensim.mot"); }),
              AllOf(HasSubstr((dir / "opensim.mot").string()), HasSubstr("is not a .mot legtrack wrote"),
                    HasSubstr("legtrack-convert")));
  WriteFileAtomically(dir / "ours.mot", "legtrack\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\n" +
                                            std::string(kLegtrackMotionMarker) + "\nendheader\n" + table);
  EXPECT_THAT(ErrorOf([&] { ReadMotionMot(dir / "ours.mot"); }),
              AllOf(HasSubstr("has no column pelvis_list, pelvis_rotation"), HasSubstr("knee_angle_r")));
}

}  // namespace
}  // namespace legtrack
