#include "sim/markers.h"

#include <cmath>

#include "model/kinematics.h"
#include "sim/body.h"
#include "sim/random.h"

namespace legtrack {
namespace {

constexpr std::uint64_t kStreamCoupling = 101;
constexpr std::uint64_t kStreamWobble = 102;
constexpr std::uint64_t kStreamNoise = 103;

struct SoftTissue {
  Eigen::Matrix<double, 3, kNumJoints> coupling = Eigen::Matrix<double, 3, kNumJoints>::Zero();
  double amplitude[3][3], frequency[3][3], phase[3][3];  // [axis][sinusoid]

  Eigen::Vector3d Offset(const JointAngles& angles, double t) const {
    Eigen::Vector3d a = coupling * angles;
    for (int axis = 0; axis < 3; ++axis) {
      for (int q = 0; q < 3; ++q) a[axis] += amplitude[axis][q] * std::sin(2.0 * M_PI * frequency[axis][q] * t + phase[axis][q]);
    }
    return a;
  }
};

SoftTissue MakeSoftTissue(const LegModel& model, int marker, const SimMarkerOptions& options, std::uint64_t seed) {
  SoftTissue st;
  const std::string& name = model.marker(marker).name;
  const int segment = model.marker_segment(marker);
  SeededRandom coupling(DeriveSeed(seed, name, kEveryFrame, kStreamCoupling));
  for (int j = 0; j < kNumJoints; ++j) {
    const int moved = model.joint_segment(j);
    // Adjacent: the joint moves this segment, or moves a child of it (talus counts with its foot).
    bool adjacent = moved == segment || model.segment_parent(moved) == segment;
    if (!adjacent && model.segment_parent(moved) >= 0) adjacent = model.segment_parent(model.segment_parent(moved)) == segment &&
                                                                  model.segment_name(model.segment_parent(moved)).rfind("talus", 0) == 0;
    for (int axis = 0; axis < 3; ++axis) {
      const double c = coupling.Normal(0.0, options.soft_tissue_gain_sd);
      if (adjacent) st.coupling(axis, j) = c;
    }
  }
  SeededRandom wobble(DeriveSeed(seed, name, kEveryFrame, kStreamWobble));
  const double amplitude = std::sqrt(2.0 / 3.0) * options.soft_tissue_sd;
  for (int axis = 0; axis < 3; ++axis) {
    for (int q = 0; q < 3; ++q) {
      st.amplitude[axis][q] = amplitude;
      st.frequency[axis][q] = wobble.Uniform(0.3, 2.0);
      st.phase[axis][q] = wobble.Uniform(0.0, 2.0 * M_PI);
    }
  }
  return st;
}

MarkerRecording Simulate(const LegModel& model, const std::vector<LegPose>& poses, const std::vector<double>& skin_times,
                         const SimMarkerOptions& options, std::uint64_t seed, const std::string& trial) {
  std::vector<std::string> names;
  for (int m = 0; m < model.num_markers(); ++m) names.push_back(model.marker(m).name);
  const int n = static_cast<int>(poses.size());
  MarkerRecording recording(names, options.frame_rate, n);
  std::vector<SoftTissue> tissue;
  for (int m = 0; m < model.num_markers(); ++m) tissue.push_back(MakeSoftTissue(model, m, options, seed));
  LegState state(model);
  for (int k = 0; k < n; ++k) {
    UpdateKinematics(model, poses[k], &state);
    recording.SetTime(k, k / options.frame_rate);
    recording.SetFrameNumber(k, k + 1);
    for (int m = 0; m < model.num_markers(); ++m) {
      const Eigen::Vector3d offset = model.marker(m).offset + tissue[m].Offset(poses[k].angles, skin_times[k]);
      Eigen::Vector3d p = SegmentPointInWorld(model, state, model.marker_segment(m), offset);
      SeededRandom noise(DeriveSeed(seed, names[m] + "/" + trial, k, kStreamNoise));
      for (int axis = 0; axis < 3; ++axis) p[axis] += noise.Normal(0.0, options.noise_sd);
      recording.SetPosition(k, m, p);
    }
  }
  return recording;
}

}  // namespace

MarkerRecording SimulateMarkerTrial(const LegModel& model, const Motion& motion, double motion_start, int num_samples,
                                    const SimMarkerOptions& options, std::uint64_t random_seed, const std::string& trial) {
  std::vector<LegPose> poses;
  std::vector<double> times;
  for (int k = 0; k < num_samples; ++k) {
    const double t = motion_start + k / options.frame_rate;
    poses.push_back(PoseAtTime(motion, t));
    times.push_back(t);
  }
  return Simulate(model, poses, times, options, random_seed, trial);
}

MarkerRecording SimulateStaticTrial(const LegModel& model, const Rigid3d& world_from_pelvis,
                                    const SimMarkerOptions& options, std::uint64_t random_seed) {
  const int n = std::max(1, static_cast<int>(std::lround(options.static_duration * options.frame_rate)));
  LegPose pose = model.StandingPose();
  pose.world_from_pelvis = world_from_pelvis;
  std::vector<LegPose> poses(n, pose);
  std::vector<double> times;
  for (int k = 0; k < n; ++k) times.push_back(k / options.frame_rate);
  return Simulate(model, poses, times, options, random_seed, "static");
}

}  // namespace legtrack
