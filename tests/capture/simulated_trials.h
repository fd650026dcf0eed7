// Noise-free marker trials of a leg model for the capture tests: a procedural motion fitted to the
// model (its standing height and joint limits) and the model's own markers posed along it.
#pragma once

#include <string>
#include <vector>

#include "capture/marker_recording.h"
#include "model/kinematics.h"
#include "model/leg_model.h"
#include "model/motion.h"

namespace legtrack::test {

// Two cycles of `kind` at the model's standing height, clamped to its joint limits.
inline Motion NoiseFreeMotion(MotionKind kind, const LegModel& model) {
  MotionOptions options;
  options.kind = kind;
  options.num_cycles = 2;
  options.pelvis_height = model.definition().standing_height;
  options.joint_limits = model.joint_limits();
  options.limit_policy = JointLimitPolicy::kClamp;
  return GenerateMotion(options);
}

// Markers of `model` at every pose of `motion`, as a recording with the model's marker names.
inline MarkerRecording SimulateMarkers(const LegModel& model, const Motion& motion,
                                       const std::string& source = "simulated.trc") {
  std::vector<std::string> names;
  for (int m = 0; m < model.num_markers(); ++m) names.push_back(model.marker(m).name);
  MarkerRecording rec(names, motion.sample_rate, static_cast<int>(motion.NumFrames()), source);
  LegState state(model);
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    UpdateKinematics(model, motion.poses[f], &state);
    for (int m = 0; m < model.num_markers(); ++m) rec.SetPosition(static_cast<int>(f), m, MarkerInWorld(model, state, m));
    rec.SetTime(static_cast<int>(f), motion.times[f]);
  }
  return rec;
}

// The first `frames` frames of a noise-free simulated walk on `model`, as markers.
inline MarkerRecording ShortWalkingMarkers(const LegModel& model, int frames = 5) {
  Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  motion.poses.resize(frames);
  motion.times.resize(frames);
  return SimulateMarkers(model, motion);
}

// Moves marker `name` of `rec` by `shift` (world, m) in every frame: a marker off its model place.
inline void ShiftMarker(MarkerRecording* rec, const std::string& name, const Eigen::Vector3d& shift) {
  const int m = rec->MarkerIndex(name);
  for (int f = 0; f < rec->NumFrames(); ++f) rec->SetPosition(f, m, rec->Position(f, m) + shift);
}

}  // namespace legtrack::test
