#include "prior/synthetic.h"

#include <cmath>
#include <numbers>
#include <random>

#include "core/error.h"
#include "core/joints.h"

namespace legtrack {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// One leg: mean + sum_h a_h cos(2 pi h phase + b_h), degrees, two harmonics per joint.
struct Curve {
  double mean, a1, b1, a2, b2;
  double At(double phase) const {
    return mean + a1 * std::cos(kTwoPi * phase + b1) + a2 * std::cos(2.0 * kTwoPi * phase + b2);
  }
};
// hip_flexion, hip_adduction, hip_rotation, knee_angle, ankle_angle, subtalar_angle.
constexpr std::array<Curve, 6> kLegCurves = {{
    {12.0, 22.0, 0.0, 3.0, 0.5},     // hip flexion: 35 at heel strike, -10 at push-off
    {2.0, 5.0, -1.3, 2.0, 0.0},      // hip adduction
    {3.0, 4.0, 1.0, 1.5, 0.3},       // hip rotation
    {25.0, 22.0, -4.5, 9.0, -2.2},   // knee: stance bump, swing peak near 60
    {2.0, 8.0, 2.2, 5.0, 1.0},       // ankle dorsiflexion
    {2.0, 4.0, 0.5, 1.0, 0.0},       // subtalar inversion
}};

}  // namespace

std::array<double, 12> WalkingLikeAngles(double phase) {
  std::array<double, 12> angles;
  for (int k = 0; k < 6; ++k) {
    angles[k] = kLegCurves[k].At(phase) * kDeg;
    angles[6 + k] = kLegCurves[k].At(phase + 0.5) * kDeg;
  }
  return angles;
}

void WalkingLikeOptions::Validate() const {
  if (num_samples < 2) ThrowInputError("num_samples", "must be >= 2");
  if (samples_per_trial < 2) ThrowInputError("samples_per_trial", "must be >= 2");
  if (!(sample_rate > 0.0)) ThrowInputError("sample_rate", "must be > 0 Hz");
  if (!(cycle_duration > 0.0)) ThrowInputError("cycle_duration", "must be > 0 s");
  if (!(cadence_variability >= 0.0 && cadence_variability < 0.5)) {
    ThrowInputError("cadence_variability", "must be in [0, 0.5)");
  }
  if (!(amplitude_variability >= 0.0)) ThrowInputError("amplitude_variability", "must be >= 0");
  if (!(offset_variability >= 0.0)) ThrowInputError("offset_variability", "must be >= 0 rad");
  if (!(noise >= 0.0)) ThrowInputError("noise", "must be >= 0 rad");
}

TrainingSet GenerateWalkingLikeTrainingSet(const WalkingLikeOptions& options) {
  options.Validate();
  std::mt19937_64 rng(options.random_seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  TrainingSet set;
  set.sample_rate = options.sample_rate;
  for (const auto name : kJointNames) set.joint_names.emplace_back(name);
  set.samples.resize(kNumJoints, options.num_samples);
  int i = 0;
  for (int trial = 0; i < options.num_samples; ++trial) {
    const double cycle = options.cycle_duration * (1.0 + options.cadence_variability * normal(rng));
    const double phase0 = uniform(rng);
    std::array<double, 12> scale, offset;
    for (int j = 0; j < kNumJoints; ++j) {
      scale[j] = 1.0 + options.amplitude_variability * normal(rng);
      offset[j] = options.offset_variability * normal(rng);
    }
    const int count = std::min(options.samples_per_trial, options.num_samples - i);
    RecordingInfo info;
    info.path = "synthetic#" + std::to_string(trial);
    info.format = "synthetic";
    info.source_model = "legtrack";
    info.source_rate = options.sample_rate;
    info.num_source_rows = count;
    info.num_samples = count;
    set.recordings.push_back(info);
    for (int f = 0; f < count; ++f, ++i) {
      const double phase = phase0 + f / (options.sample_rate * cycle);
      const std::array<double, 12> a = WalkingLikeAngles(phase);
      for (int j = 0; j < kNumJoints; ++j) {
        const double centre = kLegCurves[j % 6].mean * kDeg;
        set.samples(j, i) = centre + scale[j] * (a[j] - centre) + offset[j] + options.noise * normal(rng);
      }
      set.trial.push_back(trial);
    }
  }
  return set;
}

}  // namespace legtrack
