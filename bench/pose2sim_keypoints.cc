// Pose2Sim's triangulated keypoints (an OpenPose-style TRC) against the leg model, for the real-footage
// run of bench/track_pose2sim.sh:
//
//   pose2sim_keypoints measure   --trc KEYPOINTS.trc
//       prints `legtrack-model measured` flags: thigh = hip-knee, shank = knee-ankle, foot = heel-big
//       toe (medians over the frames, mean of both sides), height = (thigh + shank) / (0.245 + 0.246)
//       (Drillis & Contini's ratios, model/anthropometry.h).
//   pose2sim_keypoints init      --trc KEYPOINTS.trc --model SUBJECT.yaml --frame 0 --out POSE.yaml
//       the model's pose fitted to one frame's keypoints (least squares of the model's hip, knee and
//       ankle joint centres and its heel and toe markers to the keypoints, joint limits kept), as a
//       pose YAML for `legtrack-track --init`.
//   pose2sim_keypoints distances --trc KEYPOINTS.trc --model SUBJECT.yaml --angles angles.csv --out DIST.csv
//       per tracked frame the distance of the model's knee and ankle joint centres (the model's own
//       kinematics at the tracked pose) to the keypoints of the same frame number, and of its hip
//       centres' midpoint to the hip keypoints' midpoint, their means, and
//       the mean offset (model minus keypoint, world frame). With `--keypoints-rig A.yaml --rig B.yaml`
//       the keypoints are first moved from calibration A's world into B's: projected through A's
//       cameras (as the images held them when A triangulated them) and triangulated again through B's
//       (calib/calibration.h TriangulatePoint), so that a run tracked with B is compared in B's world.
//
// The TRC is Y up: world (X, Y, Z) = TRC (Z, X, Y) (the rig's world frame, z up; SOURCES.md of the data).
// Pose2Sim's hip keypoints are not anatomical hip joint centres: the fit weighs them low.
#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "bench/pose2sim_keypoints.h"
#include "calib/calibration.h"
#include "capture/trc.h"
#include "core/cli.h"
#include "core/rig_io.h"
#include "core/text.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "model/kinematics.h"
#include "model/model_io.h"
#include "model/motion_io.h"

namespace legtrack {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double MedianDistance(const Keypoints& k, const std::string& a, const std::string& b) {
  std::vector<double> d;
  for (int f = 0; f < k.recording.NumFrames(); ++f) d.push_back((k.At(f, a) - k.At(f, b)).norm());
  return Median(d);
}

int Measure(const std::string& trc) {
  const Keypoints k = ReadKeypoints(trc);
  auto both = [&](const char* a, const char* b) {
    return 0.5 * (MedianDistance(k, std::string("R") + a, std::string("R") + b) +
                  MedianDistance(k, std::string("L") + a, std::string("L") + b));
  };
  const double thigh = both("Hip", "Knee"), shank = both("Knee", "Ankle"), foot = both("Heel", "BigToe");
  const double height = (thigh + shank) / (0.245 + 0.246);
  std::cout << "--height " << height << " --thigh-length " << thigh << " --shank-length " << shank
            << " --foot-length " << foot << "\n";
  return 0;
}

// The pelvis placed between the hip keypoints, x forward (perpendicular to the hips' line, level),
// y to the left, z up.
LegPose StartPose(const Keypoints& k, int frame) {
  const Eigen::Vector3d r = k.At(frame, "RHip"), l = k.At(frame, "LHip");
  Eigen::Vector3d y = l - r;
  y.z() = 0.0;
  y.normalize();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ(), x = y.cross(z);
  LegPose pose;
  pose.world_from_pelvis.rotation.col(0) = x;
  pose.world_from_pelvis.rotation.col(1) = y;
  pose.world_from_pelvis.rotation.col(2) = z;
  pose.world_from_pelvis.translation = 0.5 * (r + l);
  return pose;
}

// Damped Gauss-Newton on the 18 stored pose parameters; the angles kept inside the joint limits.
LegPose FitPose(const LegModel& model, const Keypoints& k, int frame, double* rms) {
  const std::vector<KeypointTarget> targets = KeypointTargets(model);
  PoseParameters p = StartPose(k, frame).ToParameters();
  LegState state(model);
  const int n = static_cast<int>(targets.size());
  for (int iteration = 0; iteration < 100; ++iteration) {
    UpdateKinematics(model, p, &state);
    Eigen::MatrixXd J(3 * n, kNumPoseParameters);
    Eigen::VectorXd r(3 * n);
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d point;
      PointPoseJacobian Jp;
      LinearizeSegmentPoint(model, state, targets[i].segment, targets[i].point_in_segment,
                            RootJacobian::kStoredParameters, &point, &Jp);
      const double w = std::sqrt(targets[i].weight);
      r.segment<3>(3 * i) = w * (point - k.At(frame, targets[i].keypoint));
      J.middleRows<3>(3 * i) = w * Jp;
    }
    *rms = std::sqrt(r.squaredNorm() / n);
    Eigen::MatrixXd A = J.transpose() * J;
    A.diagonal().array() += 1e-4;
    const PoseParameters step = A.ldlt().solve(-J.transpose() * r);
    p += step;
    LegPose clamped = LegPose::FromParameters(p);
    clamped.angles = model.ClampToLimits(clamped.angles);
    p = clamped.ToParameters();
    if (step.norm() < 1e-8) break;
  }
  return LegPose::FromParameters(p);
}

int Init(const std::string& trc, const std::string& model_path, int frame, const std::string& out) {
  CheckOutputFile(out, "--out");
  const Keypoints k = ReadKeypoints(trc);
  if (frame < 0 || frame >= k.recording.NumFrames()) {
    ThrowInputError("--frame " + std::to_string(frame), "not a frame of " + trc,
                    "give 0.." + std::to_string(k.recording.NumFrames() - 1));
  }
  const LegModel model = ReadLegModel(model_path);
  double rms = 0.0;
  PoseFile pose;
  pose.pose = FitPose(model, k, frame, &rms);
  pose.frame = frame;
  OutputTransaction transaction;
  WritePoseYaml(out, pose);
  transaction.Commit();
  std::ostringstream s;
  s << "fitted frame " << frame << ": weighted RMS distance to the keypoints " << rms * 100 << " cm; wrote " << out;
  LogInfo(s.str());
  return 0;
}

// The keypoint `name` of `frame`, moved into rig `to`'s world when `from` is given (see the header).
Eigen::Vector3d KeypointIn(const Keypoints& k, int frame, const std::string& name, const Rig* from, const Rig* to) {
  const Eigen::Vector3d p = k.At(frame, name);
  if (from == nullptr) return p;
  std::vector<const Camera*> cameras;
  std::vector<Eigen::Vector2d> pixels;
  for (size_t c = 0; c < from->cameras.size(); ++c) {
    Eigen::Vector2d px;
    if (!from->cameras[c].Project(p, &px)) continue;
    cameras.push_back(&to->cameras[c]);
    pixels.push_back(px);
  }
  Eigen::Vector3d q;
  if (cameras.size() < 2 || !TriangulatePoint(cameras, pixels, &q)) {
    ThrowInputError(name + " of frame " + std::to_string(frame), "could not be triangulated through --rig",
                    "give two rigs of the same cameras");
  }
  return q;
}

int Distances(const std::string& trc, const std::string& model_path, const std::string& angles,
              const std::string& keypoints_rig, const std::string& rig_path, const std::string& out) {
  CheckOutputFile(out, "--out");
  if (keypoints_rig.empty() != rig_path.empty()) {
    ThrowInputError("--keypoints-rig / --rig", "only one of them given", "give both or neither");
  }
  const Keypoints k = ReadKeypoints(trc);
  const LegModel model = ReadLegModel(model_path);
  const Motion motion = ReadMotionCsv(angles);
  Rig from, to;
  if (!keypoints_rig.empty()) {
    from = ReadRig(keypoints_rig);
    to = ReadRig(rig_path);
    if (from.cameras.size() != to.cameras.size()) {
      ThrowInputError(rig_path, "has " + CountOf(to.cameras.size(), "camera") + ", " + keypoints_rig + " " +
                                    std::to_string(from.cameras.size()), "give two rigs of the same cameras");
    }
  }
  LegState state(model);
  // Knee and ankle centres against their keypoints, and the hip centres' midpoint (the pelvis frame's
  // origin) against the hip keypoints' (Pose2Sim's hip keypoints are not joint centres, and lie wider
  // apart than them: their midpoint is the fair comparison).
  const std::array<std::pair<const char*, const char*>, 4> joints = {
      {{"shank_r", "RKnee"}, {"talus_r", "RAnkle"}, {"shank_l", "LKnee"}, {"talus_l", "LAnkle"}}};
  const char* names[] = {"knee_r", "ankle_r", "knee_l", "ankle_l", "hip_mid"};
  constexpr size_t kPoints = 5;
  const Rig* moved_from = keypoints_rig.empty() ? nullptr : &from;
  std::vector<std::vector<double>> rows;
  std::array<double, kPoints> sum{};
  std::array<Eigen::Vector3d, kPoints> offset;
  offset.fill(Eigen::Vector3d::Zero());
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    const int frame = motion.first_frame + static_cast<int>(i);
    if (frame < 0 || frame >= k.recording.NumFrames()) continue;
    UpdateKinematics(model, motion.poses[i], &state);
    std::vector<double> row = {static_cast<double>(frame)};
    for (size_t j = 0; j < kPoints; ++j) {
      Eigen::Vector3d centre, keypoint;
      if (j < joints.size()) {
        centre = state.world_from_segment(model.SegmentIndex(joints[j].first)).translation;
        keypoint = KeypointIn(k, frame, joints[j].second, moved_from, &to);
      } else {
        centre = motion.poses[i].world_from_pelvis.translation;
        keypoint = 0.5 * (KeypointIn(k, frame, "RHip", moved_from, &to) + KeypointIn(k, frame, "LHip", moved_from, &to));
      }
      const Eigen::Vector3d d = centre - keypoint;
      row.push_back(d.norm());
      sum[j] += d.norm();
      offset[j] += d;
    }
    rows.push_back(row);
  }
  if (rows.empty()) ThrowInputError(angles, "no tracked frame is a frame of " + trc, "track frames 0..99");
  OutputTransaction transaction;
  WriteNumericCsv(out, {"frame", "knee_r_m", "ankle_r_m", "knee_l_m", "ankle_l_m", "hip_mid_m"}, rows);
  transaction.Commit();
  const double n = static_cast<double>(rows.size());
  std::ostringstream s;
  s.precision(3);
  s << "mean distance to the keypoints over " << rows.size() << " frames, cm:";
  for (size_t j = 0; j < kPoints; ++j) s << (j ? ", " : " ") << names[j] << " " << 100 * sum[j] / n;
  s << "\nmean offset, model minus keypoint (world x, y, z), cm:";
  for (size_t j = 0; j < kPoints; ++j) {
    const Eigen::Vector3d m = 100.0 * offset[j] / n;
    s << " " << names[j] << " (" << m.x() << ", " << m.y() << ", " << m.z() << ")";
  }
  s << "\nwrote " << out;
  std::cout << s.str() << "\n";
  return 0;
}

int Run(int argc, char** argv) {
  CLI::App app{"Pose2Sim keypoints against the leg model (bench/track_pose2sim.sh)"};
  app.require_subcommand(1);
  std::string trc, model, angles, keypoints_rig, rig, out;
  int frame = 0;
  CLI::App* measure = app.add_subcommand("measure", "legtrack-model measured flags from the keypoints");
  CLI::App* init = app.add_subcommand("init", "The model's pose fitted to one frame's keypoints (pose YAML)");
  CLI::App* distances = app.add_subcommand("distances", "Knee and ankle centres of a tracked run against the keypoints");
  for (CLI::App* sub : {measure, init, distances}) sub->add_option("--trc", trc, "Keypoint TRC (Pose2Sim)")->required();
  for (CLI::App* sub : {init, distances}) {
    sub->add_option("--model", model, "Subject model YAML")->required();
    sub->add_option("--out", out, "File to write")->required();
  }
  init->add_option("--frame", frame, "Frame (0-based row of the TRC)");
  distances->add_option("--angles", angles, "angles.csv of legtrack-track")->required();
  distances->add_option("--keypoints-rig", keypoints_rig, "The rig the keypoints were triangulated with (with --rig)");
  distances->add_option("--rig", rig, "The tracked run's rig: the keypoints are moved into its world");
  CLI11_PARSE(app, argc, argv);
  if (measure->parsed()) return Measure(trc);
  if (init->parsed()) return Init(trc, model, frame, out);
  return Distances(trc, model, angles, keypoints_rig, rig, out);
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
