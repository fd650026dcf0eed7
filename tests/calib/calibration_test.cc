// The multi-camera calibration against synthetic ground truth without images (issue 5's "must show"):
// a 4-camera ring rig at 1280x1024 (radius 3.5 m), a 0.5 m tag cube with 2x2 tags per face, 50 cube
// poses, corners projected through the true (distorted) cameras with 0.1 px Gaussian noise.
// Yardsticks: the same bundle adjustment started at the truth (the noise-limited optimum), and
// OpenCV's per-camera cv::calibrateCamera on the planar face views (with per-view solvePnP chained
// through the camera graph for the extrinsics: the initialisation of calib/calibration.cc).
#include "calib/calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>

#include "calib/rig_compare.h"
#include "calib/synthetic_detections.h"
#include "calib/target_generator.h"
#include "core/error.h"
#include "sim/rig_generator.h"

namespace legtrack::calib {
namespace {

struct Scene {
  Target target;
  Rig truth;  // cameras in name order (the detections' order)
  std::vector<std::string> frames;
  std::vector<Rigid3d> poses;
  Detections detections;
};

Scene MakeScene(int num_poses = 50, double noise_px = 0.1, std::uint64_t seed = 1) {
  Scene s;
  s.target = MakeCubeTarget(CubeTargetOptions{});
  RingRigOptions ro;
  ro.image_width = 1280;
  ro.image_height = 1024;
  ro.radius = 3.5;
  s.truth = GenerateRingRig(ro);
  std::sort(s.truth.cameras.begin(), s.truth.cameras.end(),
            [](const Camera& a, const Camera& b) { return a.name < b.name; });
  RandomPosesOptions po;
  po.num_poses = num_poses;
  po.random_seed = seed + 6;
  s.poses = RandomTargetPoses(po);
  for (int i = 0; i < num_poses; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d", i);
    s.frames.push_back(name);
  }
  SyntheticDetectionOptions so;
  so.noise_sigma_px = noise_px;
  so.random_seed = seed;
  s.detections = MakeSyntheticDetections(s.target, s.truth, s.frames, s.poses, so);
  return s;
}

CalibrationState TruthState(const Scene& s) {
  CalibrationState state;
  state.cameras = s.truth.cameras;
  state.frames = TimeInstants(s.detections);
  for (const std::string& f : state.frames) {
    const size_t i = std::find(s.frames.begin(), s.frames.end(), f) - s.frames.begin();
    state.world_from_target.push_back(s.poses[i]);
  }
  return state;
}

// A calibrated rig against the truth after the rigid alignment of calib/rig_compare.h (Kabsch on the
// camera centres); its max_* fields are maxima over the cameras.
RigComparison Compare(const std::vector<Camera>& est, const std::vector<Camera>& truth) {
  Rig a, b;
  a.cameras = est;
  b.cameras = truth;
  const RigComparison c = CompareRigs(b, a);
  EXPECT_EQ(c.cameras.size(), truth.size());
  EXPECT_TRUE(c.only_in_reference.empty() && c.only_in_estimate.empty());
  return c;
}

TEST(Calibration, SyntheticCubeMatchesTheNoiseLimitedOptimumAndBeatsOpenCv) {
  const Scene s = MakeScene();
  CalibrationOptions options;
  options.world.floor_frame = s.frames[0];
  // OpenCV's baseline is the initialisation; give calibrateCamera 40 of each camera's ~100 planar
  // face views (the default 20 is for speed; all ~100 take OpenCV ~15 s per camera, calibration.h).
  options.max_planar_views = 40;
  const CalibrationResult ours = Calibrate(s.target, s.detections, options);
  const CalibrationResult optimum = CalibrateFrom(s.target, s.detections, options, TruthState(s));
  ASSERT_TRUE(ours.summary.IsSolutionUsable()) << ours.summary.BriefReport();
  ASSERT_TRUE(optimum.summary.IsSolutionUsable()) << optimum.summary.BriefReport();

  const RigComparison e_ours = Compare(ours.rig.cameras, s.truth.cameras);
  const RigComparison e_opt = Compare(optimum.rig.cameras, s.truth.cameras);
  const RigComparison e_cv = Compare(ours.initial.cameras, s.truth.cameras);
  std::printf("ours:    %s\noptimum: %s\nopencv:  %s\n%s\n", e_ours.BriefReport().c_str(), e_opt.BriefReport().c_str(),
              e_cv.BriefReport().c_str(), ours.summary.BriefReport().c_str());
  for (const auto& w : ours.warnings) std::printf("warning: %s\n", w.c_str());
  for (const auto& u : ours.uncertainty) {
    std::printf("%s sd: f %.3f %.3f px, c %.3f %.3f px, centre %.2f %.2f %.2f mm, rot %.4f %.4f %.4f deg\n",
                u.camera.c_str(), u.fx_px, u.fy_px, u.cx_px, u.cy_px, u.centre_mm.x(), u.centre_mm.y(),
                u.centre_mm.z(), u.rotation_deg.x(), u.rotation_deg.y(), u.rotation_deg.z());
  }
  std::printf("wand: %d distances over %d instants, mean %.3f mm, rms %.3f mm, worst %.3f mm\n",
              ours.wand.num_distances, ours.wand.num_instants, ours.wand.mean_abs_error_mm, ours.wand.rms_error_mm,
              ours.wand.max_abs_error_mm);

  // Within 1.5x of the noise-limited optimum (small absolute floors: both land in the same minimum).
  EXPECT_LE(e_ours.max_focal_rel, 1.5 * e_opt.max_focal_rel + 2e-5);
  EXPECT_LE(e_ours.max_principal_px, 1.5 * e_opt.max_principal_px + 0.02);
  EXPECT_LE(e_ours.max_centre_mm, 1.5 * e_opt.max_centre_mm + 0.1);
  EXPECT_LE(e_ours.max_rotation_deg, 1.5 * e_opt.max_rotation_deg + 0.001);
  // The expectations: focal near 0.03 %, centres within a few mm.
  EXPECT_LT(e_ours.max_focal_rel, 1e-3);
  EXPECT_LT(e_ours.max_centre_mm, 5.0);
  EXPECT_LE(ours.summary.rms_px, 0.3);
  EXPECT_NEAR(ours.summary.rms_px, 0.1 * std::sqrt(2.0), 0.03);  // 2-D noise of 0.1 px per coordinate
  // A clear margin over OpenCV's per-camera calibration.
  EXPECT_LT(e_ours.max_focal_rel, 0.5 * e_cv.max_focal_rel);
  EXPECT_LT(e_ours.max_centre_mm, 0.5 * e_cv.max_centre_mm);
  // The report's figures.
  ASSERT_EQ(ours.uncertainty.size(), 4u);
  for (const auto& u : ours.uncertainty) {
    EXPECT_TRUE(u.valid);
    EXPECT_GT(u.fx_px, 0);
    EXPECT_LT(u.fx_px, 5);
    EXPECT_EQ(u.distortion(4), 0);  // k3 fixed by default
  }
  EXPECT_GT(ours.wand.num_distances, 1000);
  EXPECT_LT(ours.wand.mean_abs_error_mm, 0.5);
  EXPECT_EQ(ours.rig.world.kind, WorldFrameKind::kFloor);
  EXPECT_EQ(ours.rig.summary.size(), 4u);
  EXPECT_EQ(ours.summary.num_outliers, 0);
  for (const auto& t : ours.time_offsets) EXPECT_FALSE(t.suspicious) << t.camera << " " << t.offset_frames;
  EXPECT_TRUE(ours.rig.Validate().empty()) << ours.rig.Validate();
}

TEST(Calibration, NoiseFreeTruthHasZeroResidual) {
  // The Ceres functor and core/camera.h's projection agree: started at the truth without noise the
  // residuals vanish.
  const Scene s = MakeScene(20, 0.0);
  CalibrationOptions options;
  options.compute_covariance = false;
  const CalibrationResult r = CalibrateFrom(s.target, s.detections, options, TruthState(s));
  EXPECT_LT(r.summary.initial_rms_px, 1e-9);
  EXPECT_LT(r.summary.rms_px, 1e-7);
  EXPECT_EQ(r.rig.world.kind, WorldFrameKind::kTarget);
}

TEST(Calibration, RejectsAndReportsOutliers) {
  Scene s = MakeScene(30);
  // Three gross corner errors.
  s.detections.cameras[1].frames[2].tags[0].corners[1] += Eigen::Vector2d(6, -4);
  s.detections.cameras[2].frames[5].tags[1].corners[3] += Eigen::Vector2d(-8, 0);
  s.detections.cameras[0].frames[7].tags[0].corners[0] += Eigen::Vector2d(0, 10);
  CalibrationOptions options;
  options.compute_covariance = false;
  const CalibrationResult r = Calibrate(s.target, s.detections, options);
  std::printf("%s\n", r.summary.BriefReport().c_str());
  EXPECT_EQ(r.summary.num_outliers, 3);
  int found = 0;
  for (const auto& o : r.observations) {
    if (!o.outlier) continue;
    ++found;
    EXPECT_GT(o.Norm(), 3.0);
    if (o.camera == s.detections.cameras[1].name) {
      EXPECT_EQ(o.frame, s.detections.cameras[1].frames[2].frame);
      EXPECT_EQ(o.tag_id, s.detections.cameras[1].frames[2].tags[0].id);
      EXPECT_EQ(o.corner, 1);
    }
  }
  EXPECT_EQ(found, 3);
  EXPECT_LT(r.summary.rms_px, 0.2);
}

TEST(Calibration, FixedIntrinsicsAreKept) {
  const Scene s = MakeScene(30);
  Rig fixed;
  fixed.cameras = {s.truth.cameras[2]};
  CalibrationOptions options;
  options.compute_covariance = false;
  const CalibrationResult r = Calibrate(s.target, s.detections, options, &fixed);
  EXPECT_EQ(r.rig.cameras[2].IntrinsicsVector(), s.truth.cameras[2].IntrinsicsVector());
  EXPECT_NE(r.rig.cameras[1].IntrinsicsVector(), s.truth.cameras[1].IntrinsicsVector());
  Rig wrong_size = fixed;
  wrong_size.cameras[0].width = 640;
  EXPECT_THROW(Calibrate(s.target, s.detections, options, &wrong_size), InputError);
}

TEST(Calibration, DetectsATimeOffset) {
  // A cube moved along a smooth path; camera 3's images are taken 0.5 frames late.
  Scene s = MakeScene(10);
  const int n = 80;
  auto pose_at = [](double t) {
    const Eigen::Vector3d p(0.5 * std::cos(0.05 * t), 0.5 * std::sin(0.07 * t), 0.9 + 0.3 * std::sin(0.04 * t));
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.03 * t, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.6 + 0.02 * t, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    return Rigid3d(r, p);
  };
  std::vector<Rigid3d> on_time, late;
  s.frames.clear();
  for (int i = 0; i < n; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d", i);
    s.frames.push_back(name);
    on_time.push_back(pose_at(i));
    late.push_back(pose_at(i + 0.5));
  }
  Detections det = MakeSyntheticDetections(s.target, s.truth, s.frames, on_time);
  const Detections shifted = MakeSyntheticDetections(s.target, s.truth, s.frames, late);
  det.cameras[2] = shifted.cameras[2];
  CalibrationOptions options;
  options.compute_covariance = false;
  options.frame_rate = 60;
  const CalibrationResult r = Calibrate(s.target, det, options);
  ASSERT_EQ(r.time_offsets.size(), 4u);
  for (const auto& t : r.time_offsets) std::printf("%s: %.3f +- %.3f frames over %d\n", t.camera.c_str(), t.offset_frames, t.standard_error_frames, t.num_instants);
  EXPECT_TRUE(r.time_offsets[2].suspicious);
  // The bundle adjustment absorbs part of the offset into the camera's pose (calibration.h): the
  // estimate is a lower bound, about half the true 0.5 frames here.
  EXPECT_GT(r.time_offsets[2].offset_frames, 0.15);
  EXPECT_LT(r.time_offsets[2].offset_frames, 0.6);
  EXPECT_NEAR(r.time_offsets[2].offset_seconds, r.time_offsets[2].offset_frames / 60, 1e-12);
  for (int c : {0, 1, 3}) EXPECT_LT(std::abs(r.time_offsets[c].offset_frames), std::abs(r.time_offsets[2].offset_frames));
}

TEST(Calibration, BadInputIsNamed) {
  const Scene s = MakeScene(30);
  CalibrationOptions options;
  options.compute_covariance = false;
  // No detections at all.
  Detections none = s.detections;
  for (auto& c : none.cameras) c.frames.clear();
  EXPECT_THROW(Calibrate(s.target, none, options), InputError);
  // A camera that saw nothing.
  Detections blind = s.detections;
  blind.cameras[3].frames.clear();
  try {
    Calibrate(s.target, blind, options);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(s.detections.cameras[3].name), std::string::npos) << e.what();
  }
  // Two groups of cameras that never see the target at the same time.
  Detections split = s.detections;
  for (size_t c = 0; c < split.cameras.size(); ++c) {
    auto& frames = split.cameras[c].frames;
    frames.erase(std::remove_if(frames.begin(), frames.end(),
                                [&](const FrameDetections& f) { return (std::stoi(f.frame) % 2 == 0) == (c < 2); }),
                 frames.end());
  }
  try {
    Calibrate(s.target, split, options);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("2 groups"), std::string::npos) << m;
    EXPECT_NE(m.find("{cam1, cam2}"), std::string::npos) << m;
    EXPECT_NE(m.find("{cam3, cam4}"), std::string::npos) << m;
  }
  // A floor frame that does not exist.
  CalibrationOptions floor = options;
  floor.world.floor_frame = "nope";
  EXPECT_THROW(Calibrate(s.target, s.detections, floor), InputError);
  // Bad options.
  CalibrationOptions bad = options;
  bad.huber_scale_px = 0;
  EXPECT_THROW(ValidateCalibrationOptions(bad), InputError);
  EXPECT_NO_THROW(ValidateCalibrationOptions(CalibrationOptions{}));
}

TEST(Calibration, FramesSeenByOneCameraAreReportedNotDropped) {
  Scene s = MakeScene(30);
  // An instant only camera 1 saw.
  FrameDetections extra = s.detections.cameras[0].frames[0];
  extra.frame = "solo";
  s.detections.cameras[0].frames.push_back(extra);
  CalibrationOptions options;
  options.compute_covariance = false;
  const CalibrationResult r = Calibrate(s.target, s.detections, options);
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("one camera only") != std::string::npos && w.find("solo") != std::string::npos;
  EXPECT_TRUE(warned);
  bool used = false;
  for (const auto& o : r.observations) used |= o.frame == "solo" && !o.outlier;
  EXPECT_TRUE(used);
}

TEST(Calibration, TriangulatesThroughDistortedCameras) {
  const Scene s = MakeScene(1);
  const Eigen::Vector3d x(0.1, -0.2, 1.0);
  std::vector<const Camera*> cams;
  std::vector<Eigen::Vector2d> pixels;
  for (const Camera& c : s.truth.cameras) {
    Eigen::Vector2d p;
    ASSERT_TRUE(c.Project(x, &p));
    cams.push_back(&c);
    pixels.push_back(p);
  }
  Eigen::Vector3d y;
  ASSERT_TRUE(TriangulatePoint(cams, pixels, &y));
  EXPECT_LT((y - x).norm(), 1e-9);
  EXPECT_FALSE(TriangulatePoint({cams[0]}, {pixels[0]}, &y));
}

}  // namespace
}  // namespace legtrack::calib
