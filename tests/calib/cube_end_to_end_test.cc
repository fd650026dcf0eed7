// The calibration issue's first "must show", end to end from rendered images: a synthetic session
// (sim/) renders its cube calibration views for four cameras at 1280x1024 on a ring of 3.5 m radius
// (0.5 m cube, 2 x 2 tags per face, 50 poses through the volume, the last on the floor, sensor
// noise), the AprilTag library detects them (decimation 1, edge-line refinement), and the calibration
// runs on those detections. Yardsticks on the same detections: the bundle adjustment started at the
// truth (the noise-limited optimum) and OpenCV's per-camera cv::calibrateCamera (the calibration's
// initialisation, calib/calibration.h). Figures after the rigid alignment of calib/rig_compare.h.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "calib/calibration.h"
#include "calib/detection_run.h"
#include "calib/rig_compare.h"
#include "calib/target.h"
#include "core/rig_io.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/calib/rig_expectations.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Rig WithCameras(const std::vector<Camera>& cameras) {
  Rig rig;
  rig.cameras = cameras;
  return rig;
}

void Print(const char* label, const RigComparison& c) {
  std::printf("%-8s %s\n", label, c.BriefReport().c_str());
}

TEST(CubeEndToEnd, RenderedViewsCalibrateToTheNoiseLimitedOptimumAndBeatOpenCv) {
  ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kClean);
  s.num_frames = 1;
  s.num_threads = 0;
  s.ring.num_cameras = 4;
  s.ring.radius = 3.5;
  s.ring.image_width = 1280;
  s.ring.image_height = 1024;
  s.calibration.num_views = 50;
  s.calibration.edge_length = 0.5;
  s.calibration.tags_per_face = 2;
  // The tags' edges are exact at any N (exact footprint integration); 2 x 2 anti-aliases the cube's
  // outline and costs a quarter of the default 4 x 4.
  s.calibration.samples_per_axis = 2;
  s.scene.supersample = 1;  // the session's lab backgrounds (no session images are written)
  s.outputs.images = s.outputs.truth_buffers = s.outputs.markers = s.outputs.scan = s.outputs.preview = false;
  s.outputs.calibration = true;
  const fs::path dir = test::OutputPath("cube_e2e");
  SimulateRunOptions quiet;
  quiet.progress.mode = ProgressOptions::Mode::kNever;
  auto start = std::chrono::steady_clock::now();
  SimulateSession(s, dir, quiet);
  const double render_seconds = SecondsSince(start);

  const Target target = ReadTarget(dir / "calibration" / "cube.yaml");
  DetectionRunOptions run;
  run.detector.decimation = 1;
  run.detector.refinement = CornerRefinement::kEdgeLines;
  run.progress.mode = ProgressOptions::Mode::kNever;
  start = std::chrono::steady_clock::now();
  DetectionRunSummary detection_summary;
  const Detections detections =
      RunDetection(target, dir / "calibration", dir / "detections", run, &detection_summary);
  const double detect_seconds = SecondsSince(start);
  ASSERT_EQ(detections.cameras.size(), 4u);
  EXPECT_EQ(detection_summary.num_images, 200);

  // The truth, in the detections' camera order, and the cube's true pose per time instant.
  const Rig truth_rig = ReadRig(dir / "rig.yaml");
  std::vector<Camera> truth;
  for (const CameraDetections& c : detections.cameras) {
    const Camera* cam = truth_rig.Find(c.name);
    ASSERT_NE(cam, nullptr) << c.name;
    truth.push_back(*cam);
  }
  const YAML::Node poses = YAML::LoadFile((dir / "calibration" / "cube_poses.yaml").string());
  ASSERT_EQ(poses["views"].size(), 50u);
  CalibrationState at_truth;
  at_truth.cameras = truth;
  at_truth.frames = TimeInstants(detections);
  for (const std::string& frame : at_truth.frames) {
    std::optional<Rigid3d> pose;
    for (const YAML::Node& v : poses["views"]) {
      if (v["name"].as<std::string>() != frame) continue;
      const auto R = v["world_from_cube"]["R"].as<std::vector<double>>();
      const auto t = v["world_from_cube"]["t"].as<std::vector<double>>();
      Rigid3d p;
      p.rotation << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
      p.translation << t[0], t[1], t[2];
      pose = p;
    }
    ASSERT_TRUE(pose.has_value()) << frame;
    at_truth.world_from_target.push_back(pose);
  }

  CalibrationOptions options;
  options.world.floor_frame = "view_049";  // the last pose lies on the floor
  options.max_planar_views = 40;           // as the synthetic-detection test (calibration_test.cc)
  start = std::chrono::steady_clock::now();
  const CalibrationResult ours = Calibrate(target, detections, options);
  const double calibrate_seconds = SecondsSince(start);
  const CalibrationResult optimum = CalibrateFrom(target, detections, options, at_truth);
  ASSERT_TRUE(ours.summary.IsSolutionUsable()) << ours.summary.BriefReport();
  ASSERT_TRUE(optimum.summary.IsSolutionUsable()) << optimum.summary.BriefReport();

  const Rig truth_sorted = WithCameras(truth);
  const RigComparison e_ours = CompareRigs(truth_sorted, ours.rig);
  const RigComparison e_opt = CompareRigs(truth_sorted, optimum.rig);
  const RigComparison e_cv = CompareRigs(truth_sorted, WithCameras(ours.initial.cameras));
  std::printf("rendered 200 views in %.1f s, detected %d tags in %.1f s, calibrated in %.1f s\n", render_seconds,
              detections.NumTags(), detect_seconds, calibrate_seconds);
  Print("ours:", e_ours);
  Print("optimum:", e_opt);
  Print("opencv:", e_cv);
  std::printf("%s\noptimum: %s\n", ours.summary.BriefReport().c_str(), optimum.summary.BriefReport().c_str());
  for (const auto& w : ours.warnings) std::printf("warning: %s\n", w.c_str());
  std::printf("wand: %d distances, mean %.3f mm, worst %.3f mm\n", ours.wand.num_distances,
              ours.wand.mean_abs_error_mm, ours.wand.max_abs_error_mm);

  // Enough of the cube seen: ~2.5 faces x 4 tags per view and camera.
  EXPECT_GT(detections.NumTags(), 200 * 6);
  test::ExpectNearNoiseLimitedOptimum(e_ours, e_opt, e_cv, ours.summary.rms_px);
  EXPECT_EQ(ours.rig.world.kind, WorldFrameKind::kFloor);
  // The 200 images take ~140 MB: kept only when something failed.
  if (!HasFailure()) fs::remove_all(dir.parent_path());
}

}  // namespace
}  // namespace legtrack
