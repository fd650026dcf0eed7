// Walking-like joint-angle data made by the project itself (no foreign data), for tests, benchmarks
// and demos: each joint follows a few-harmonic curve over the gait phase shaped like published
// normative sagittal/frontal/transverse gait curves (hip flexion about -10..35 deg, knee 5..60 deg
// with a stance bump, ankle -15..15 deg), the left leg half a cycle behind the right. Trials differ by
// cadence, amplitude and offset; frames carry measurement noise.
#pragma once

#include <array>
#include <cstdint>

#include "prior/training_set.h"

namespace legtrack {

// The 12 joint angles (radians, kJointNames order) of the mean walking-like curve at `phase` of the
// gait cycle (phase in cycles; 0 = right heel strike, periodic with period 1).
std::array<double, 12> WalkingLikeAngles(double phase);

struct WalkingLikeOptions {
  // Total samples (>= 2), split into trials of samples_per_trial (the last may be shorter).
  int num_samples = 480;
  // Frames per trial (>= 2); 240 at 60 Hz is 4 s, about 4 gait cycles.
  int samples_per_trial = 240;
  // Frame rate of the generated data, Hz (> 0).
  double sample_rate = 60.0;
  // Mean gait-cycle duration, seconds (> 0); trials scatter by cadence_variability (relative).
  double cycle_duration = 1.1;
  double cadence_variability = 0.05;
  // Relative scatter of each trial's curve amplitudes (>= 0) and absolute offsets, radians (>= 0).
  double amplitude_variability = 0.08;
  double offset_variability = 0.03;
  // Per-frame, per-joint Gaussian noise, radians (>= 0; marker-based IK is good to about 0.01-0.05).
  double noise = 0.005;
  // Seed of every random draw above; same seed, same data.
  uint64_t random_seed = 1;
  void Validate() const;
};

// The training set (all 12 joints, one recording entry per trial named "synthetic#<k>").
TrainingSet GenerateWalkingLikeTrainingSet(const WalkingLikeOptions& options);

}  // namespace legtrack
