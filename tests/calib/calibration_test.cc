// The multi-camera calibration against synthetic ground truth without images (issue 5's "must show"):
// a 4-camera ring rig at 1280x1024 (radius 3.5 m), a 0.5 m tag cube with 2x2 tags per face, 50 cube
// poses, corners projected through the true (distorted) cameras with 0.1 px Gaussian noise.
// Yardsticks: the same bundle adjustment started at the truth (the noise-limited optimum), and
// OpenCV's per-camera cv::calibrateCamera on the planar face views (with per-view solvePnP chained
// through the camera graph for the extrinsics: the initialisation of calib/calibration.cc).
#include "calib/calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <random>

#include "calib/rig_compare.h"
#include "calib/synthetic_detections.h"
#include "calib/target_generator.h"
#include "core/error.h"
#include "sim/rig_generator.h"
#include "tests/calib/rig_expectations.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

bool HasWarning(const CalibrationResult& r, const std::string& camera, const std::string& text);

struct Scene {
  Target target;
  Rig truth;  // cameras in name order (the detections' order)
  std::vector<std::string> frames;
  std::vector<Rigid3d> poses;
  Detections detections;
};

Scene MakeScene(int num_poses = 50, double noise_px = 0.1, std::uint64_t seed = 1,
                const RandomPosesOptions* poses = nullptr) {
  Scene s;
  s.target = MakeCubeTarget(CubeTargetOptions{});
  RingRigOptions ro;
  ro.image_width = 1280;
  ro.image_height = 1024;
  ro.radius = 3.5;
  s.truth = GenerateRingRig(ro);
  std::sort(s.truth.cameras.begin(), s.truth.cameras.end(),
            [](const Camera& a, const Camera& b) { return a.name < b.name; });
  RandomPosesOptions po = poses != nullptr ? *poses : RandomPosesOptions{};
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

  test::ExpectNearNoiseLimitedOptimum(e_ours, e_opt, e_cv, ours.summary.rms_px);
  // A well-posed calibration: none of the plausibility checks (issue 16) fires.
  EXPECT_TRUE(ours.summary.unusable_because.empty());
  for (const std::string& w : ours.warnings) {
    for (const char* check : {"principal point", "focal length", "cannot be inverted", "undetermined"}) {
      EXPECT_EQ(w.find(check), std::string::npos) << w;
    }
  }
  EXPECT_NEAR(ours.summary.rms_px, 0.1 * std::sqrt(2.0), 0.03);  // 2-D noise of 0.1 px per coordinate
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
  options.min_coverage_warning = 1;  // every camera warns about its coverage
  const CalibrationResult r = Calibrate(s.target, s.detections, options, &fixed);
  EXPECT_EQ(r.rig.cameras[2].IntrinsicsVector(), s.truth.cameras[2].IntrinsicsVector());
  // Issue 16: the coverage warning of a camera with fixed intrinsics does not say its distortion is
  // guessed (it is not estimated); an estimated camera's still does.
  const std::string fixed_name = s.truth.cameras[2].name, free_name = s.truth.cameras[1].name;
  EXPECT_TRUE(HasWarning(r, fixed_name, "so only its pose rests on these views"));
  EXPECT_FALSE(HasWarning(r, fixed_name, "otherwise guessed"));
  EXPECT_TRUE(HasWarning(r, free_name, "otherwise guessed"));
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
  EXPECT_THROW(bad.Validate(), InputError);
  EXPECT_NO_THROW(CalibrationOptions{}.Validate());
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

// Issue 16: the cube's YAML without `face:` names (optional in the target contract) calibrates to the same
// figures as with them: the planar views of the initialisation come from the tags' geometry.
TEST(Calibration, ACubeWithoutFaceNamesCalibratesToTheSameFigures) {
  const Scene s = MakeScene(20);
  Target unnamed = s.target;
  for (PrintedTag& tag : unnamed.tags) tag.face.clear();
  unnamed.faces.clear();
  const TargetPlanes planes = FindTargetPlanes(unnamed);
  EXPECT_EQ(planes.num_planes, 6);
  EXPECT_EQ(planes.tags_in_plane, std::vector<int>(6, 4));
  CalibrationOptions options;
  options.world.floor_frame = s.frames[0];
  const CalibrationResult named = Calibrate(s.target, s.detections, options);
  const CalibrationResult bare = Calibrate(unnamed, s.detections, options);
  ASSERT_TRUE(bare.summary.IsSolutionUsable()) << bare.summary.BriefReport();
  ASSERT_EQ(bare.rig.cameras.size(), named.rig.cameras.size());
  // The same planar views and the same solve: equal to the last digits that multi-threaded sums vary in
  // (OpenCV's and Ceres' threads add in varying order: ~1e-9 relative between two runs of either).
  auto same = [](const Vector9d& a, const Vector9d& b) { return ((a - b).array().abs() <= 1e-7 * (1 + b.array().abs())).all(); };
  for (size_t c = 0; c < named.rig.cameras.size(); ++c) {
    EXPECT_TRUE(same(bare.initial.cameras[c].IntrinsicsVector(), named.initial.cameras[c].IntrinsicsVector())) << c;
    EXPECT_TRUE(same(bare.rig.cameras[c].IntrinsicsVector(), named.rig.cameras[c].IntrinsicsVector())) << c;
    EXPECT_LT((bare.rig.cameras[c].cam_from_world.translation - named.rig.cameras[c].cam_from_world.translation).norm(), 1e-8);
  }
  EXPECT_NEAR(bare.summary.rms_px, named.summary.rms_px, 1e-9);
  EXPECT_EQ(bare.summary.num_observations, named.summary.num_observations);
  EXPECT_EQ(bare.wand.num_distances, named.wand.num_distances);
  EXPECT_GT(bare.wand.num_distances, 100);
  EXPECT_NEAR(bare.wand.mean_abs_error_mm, named.wand.mean_abs_error_mm, 1e-6);
}

// Issue 16: a target on which no plane holds min_face_tags tags cannot initialise any camera's intrinsics:
// the message is about the target, not the images.
TEST(Calibration, ATargetWithoutAPlaneOfTwoTagsIsATargetError) {
  CubeTargetOptions one;
  one.tags_per_face = 1;
  one.margin = 0.05;
  const Target target = MakeCubeTarget(one);
  const Scene s = MakeScene(10);
  const Detections det = MakeSyntheticDetections(target, s.truth, s.frames, s.poses);
  CalibrationOptions options;
  options.compute_covariance = false;
  const std::string message = test::ErrorOf([&] { Calibrate(target, det, options); });
  EXPECT_EQ(message.rfind("target: no plane of the target holds >= 2 tags: its 6 tags lie in 6 planes (at most 1 tag "
                          "in one)",
                          0),
            0u)
      << message;
  EXPECT_EQ(message.find("Add views"), std::string::npos) << message;
  EXPECT_EQ(test::ErrorOf([&] { CheckTargetPlanes(target, "one.yaml", 2); }).rfind("one.yaml: no plane", 0), 0u);
  EXPECT_EQ(test::ErrorOf([&] { CheckTargetPlanes(target, "one.yaml", 1); }), "(no error)");
  // With every camera's intrinsics given it calibrates (the planes are needed for the intrinsics only).
  EXPECT_EQ(test::ErrorOf([&] { Calibrate(target, det, options, &s.truth); }), "(no error)");
}

// Issue 16: an unobservable calibration (a stereo pair, 30 frames over 1.5 s of a hand-held AprilGrid barely
// moved, free intrinsics) is not reported as usable: it warns, says what to do, and `usable` is false.
TEST(Calibration, AnUnobservableHandHeldStereoSequenceIsNotUsable) {
  const Target grid = MakeAprilGridTarget(AprilGridTargetOptions{});
  Rig rig;
  for (int i = 0; i < 2; ++i) {
    Camera cam;
    cam.name = i == 0 ? "left" : "right";
    cam.width = 752;
    cam.height = 480;
    cam.fx = cam.fy = 460;
    cam.cx = 376;
    cam.cy = 240;
    cam.distortion = {-0.28, 0.07, 0, 0, 0};
    cam.cam_from_world = Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.11 * i, 0, 0));
    rig.cameras.push_back(cam);
  }
  // The grid 1.2 m in front, facing the cameras (its z towards them), centred, wobbling by a few mm and
  // a few tenths of a degree (a hand holding it still).
  std::mt19937 random(5);
  std::normal_distribution<double> wobble(0.0, 1.0);
  std::vector<std::string> frames;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 30; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d", i);
    frames.push_back(name);
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.005 * wobble(random), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.005 * wobble(random), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.005 * wobble(random), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    const Eigen::Vector3d t(-0.35 + 0.004 * wobble(random), 0.35 + 0.004 * wobble(random), 1.2 + 0.004 * wobble(random));
    poses.emplace_back(r, t);
  }
  SyntheticDetectionOptions so;
  so.noise_sigma_px = 0.2;
  const Detections det = MakeSyntheticDetections(grid, rig, frames, poses, so);
  ASSERT_EQ(det.cameras.size(), 2u);
  CalibrationOptions options;
  const CalibrationResult r = Calibrate(grid, det, options);
  std::printf("%s\n", r.summary.BriefReport().c_str());
  for (const Camera& c : r.rig.cameras) std::printf("%s: f %.1f %.1f c %.1f %.1f\n", c.name.c_str(), c.fx, c.fy, c.cx, c.cy);
  for (const auto& u : r.uncertainty) std::printf("%s sd: f %.2f %.2f c %.2f %.2f\n", u.camera.c_str(), u.fx_px, u.fy_px, u.cx_px, u.cy_px);
  for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
  EXPECT_FALSE(r.summary.IsSolutionUsable());
  ASSERT_FALSE(r.summary.unusable_because.empty());
  bool undetermined = false;
  for (const std::string& why : r.summary.unusable_because) {
    undetermined |= why.find("undetermined") != std::string::npos || why.find("outside its") != std::string::npos;
    EXPECT_NE(why.find("add views"), std::string::npos) << why;
    EXPECT_NE(why.find("--fix-principal-point"), std::string::npos) << why;
    EXPECT_NE(std::find(r.warnings.begin(), r.warnings.end(), why), r.warnings.end()) << why;
  }
  EXPECT_TRUE(undetermined);
  EXPECT_FALSE(r.wand.not_applicable.empty());  // a flat target has no wand check
  EXPECT_NE(r.wand.not_applicable.find("the target is flat"), std::string::npos) << r.wand.not_applicable;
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

// ---------------------------------------------------------------------------------------------------
// The projected pixel's standard deviation from the intrinsics' covariance
// (calib/calibration_uncertainty.h).

// The cube's poses kept in a box of +-half_width (x, y) and the given heights: 0.15 m and 0.85-1.15 m
// keep it in the middle of every ring camera's image, 1.2 m and 0.3-2.2 m (the demo session's
// volume) carry it to the image borders.
RandomPosesOptions PoseBox(double half_width, double min_height, double max_height) {
  RandomPosesOptions po;
  po.min_position = Eigen::Vector3d(-half_width, -half_width, min_height);
  po.max_position = Eigen::Vector3d(half_width, half_width, max_height);
  po.first_on_floor = false;
  return po;
}

bool HasWarning(const CalibrationResult& r, const std::string& camera, const std::string& text) {
  for (const std::string& w : r.warnings) {
    if (w.find("camera " + camera + ":") != std::string::npos && w.find(text) != std::string::npos) return true;
  }
  return false;
}

const char* const kExtrapolated = "move the target into the image corners";

TEST(PixelUncertainty, FirstOrderSigmaAgreesWithAMonteCarloOfTheIntrinsics) {
  // A calibration whose extrapolation is large (the cube in the image centre): the most nonlinear
  // case for the first-order propagation (k1 k2 multiply fx, and r^4 grows fast).
  const RandomPosesOptions box = PoseBox(0.15, 0.85, 1.15);
  const Scene s = MakeScene(40, 0.1, 3, &box);
  const CalibrationResult r = Calibrate(s.target, s.detections, CalibrationOptions{});
  ASSERT_TRUE(r.summary.IsSolutionUsable());
  ASSERT_EQ(r.uncertainty.size(), 4u);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  for (int c : {0, 2}) {
    const Camera& camera = r.rig.cameras[c];
    const Matrix9d& cov = r.uncertainty[c].intrinsics_covariance;
    ASSERT_TRUE(r.uncertainty[c].valid);
    // Its diagonal are the reported standard deviations.
    EXPECT_NEAR(std::sqrt(cov(0, 0)), r.uncertainty[c].fx_px, 1e-12);
    EXPECT_NEAR(std::sqrt(cov(5, 5)), r.uncertainty[c].distortion(1), 1e-15);
    // Intrinsics drawn from N(estimate, cov): cov = V D V^T, sample = estimate + V sqrt(D) z.
    Eigen::SelfAdjointEigenSolver<Matrix9d> eig(cov);
    const Matrix9d root = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
    const int n = 4000;
    std::vector<Camera> samples(n, camera);
    for (Camera& sample : samples) {
      Vector9d z;
      for (int i = 0; i < 9; ++i) z(i) = normal(rng);
      sample.SetIntrinsicsVector(camera.IntrinsicsVector() + root * z);
    }
    const double w = camera.width - 1.0, h = camera.height - 1.0;
    for (const Eigen::Vector2d& pixel :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, h), Eigen::Vector2d(w, 0), Eigen::Vector2d(0.5 * w, 0),
          Eigen::Vector2d(0, 0.5 * h), Eigen::Vector2d(0.5 * w, 0.5 * h), Eigen::Vector2d(0.3 * w, 0.6 * h)}) {
      double sigma = 0;
      Eigen::Matrix2d pixel_cov;
      ASSERT_TRUE(PixelSigma(camera, cov, pixel, &sigma, &pixel_cov));
      // The pixel's ray (fixed), projected through every drawn camera.
      const UndistortResult ray = camera.PixelToNormalized(pixel);
      ASSERT_TRUE(ray.IsUsable());
      const Eigen::Vector3d point(ray.normalized.x(), ray.normalized.y(), 1.0);
      double sum2 = 0;
      Eigen::Matrix2d mc_cov = Eigen::Matrix2d::Zero();
      for (const Camera& sample : samples) {
        Eigen::Vector2d p;
        ASSERT_TRUE(sample.ProjectPointInCam(point, &p));
        const Eigen::Vector2d d = p - pixel;
        sum2 += d.squaredNorm();
        mc_cov += d * d.transpose();
      }
      const double mc = std::sqrt(sum2 / n);
      mc_cov /= n;
      std::printf("%s pixel (%6.1f, %6.1f): first order %.4f px, Monte-Carlo %.4f px (%+.1f %%)\n",
                  camera.name.c_str(), pixel.x(), pixel.y(), sigma, mc, 100 * (sigma / mc - 1));
      EXPECT_NEAR(sigma, mc, 0.1 * mc) << camera.name << " at " << pixel.transpose();
      EXPECT_NEAR(pixel_cov(0, 0), mc_cov(0, 0), 0.2 * mc_cov(0, 0));  // variances: 2 x the relative error
      EXPECT_NEAR(pixel_cov(1, 1), mc_cov(1, 1), 0.2 * mc_cov(1, 1));
    }
  }
}

TEST(PixelUncertainty, WarnsForATargetOnlyInTheImageCentreNotForOneCoveringTheImage) {
  CalibrationOptions options;
  options.min_coverage_warning = 0.3;  // the old default, to show the coverage warning staying quiet
  const RandomPosesOptions centre_box = PoseBox(0.15, 0.85, 1.15);
  const RandomPosesOptions middle_box = PoseBox(0.6, 0.4, 1.4);  // the simulator's default volume
  const RandomPosesOptions wide_box = PoseBox(1.2, 0.3, 2.2);    // the demo's volume
  const Scene centre = MakeScene(40, 0.1, 3, &centre_box);
  const Scene middle = MakeScene(40, 0.1, 4, &middle_box);
  const Scene wide = MakeScene(60, 0.1, 5, &wide_box);
  const CalibrationResult rc = Calibrate(centre.target, centre.detections, options);
  const CalibrationResult rm = Calibrate(middle.target, middle.detections, options);
  const CalibrationResult rw = Calibrate(wide.target, wide.detections, options);
  for (const CalibrationResult* r : {&rc, &rm, &rw}) {
    ASSERT_TRUE(r->summary.IsSolutionUsable());
    ASSERT_EQ(r->pixel_uncertainty.size(), 4u);
    std::printf("%s\n", r->summary.BriefReport().c_str());
    for (size_t c = 0; c < 4; ++c) {
      std::printf("  coverage %.3f, %s\n", r->cameras[c].coverage, r->pixel_uncertainty[c].BriefReport().c_str());
    }
    for (const std::string& w : r->warnings) std::printf("  warning: %s\n", w.c_str());
  }
  for (size_t c = 0; c < 4; ++c) {
    const std::string name = rc.cameras[c].camera;
    // Centre only: the image corners are an extrapolation, several times the observed region's figure.
    const CameraPixelUncertainty& uc = rc.pixel_uncertainty[c];
    EXPECT_TRUE(uc.valid && uc.has_observed);
    EXPECT_GT(uc.max_image_px, 3 * uc.max_observed_px) << name;
    EXPECT_NE(uc.max_image_where.find("corner"), std::string::npos) << uc.max_image_where;
    EXPECT_TRUE(HasWarning(rc, name, kExtrapolated)) << name;
    EXPECT_TRUE(HasWarning(rc, name, uc.max_image_where)) << name;
    // The simulator's default volume (the demo's failure): the coverage passes the old 0.3, the pixel
    // warning fires.
    const CameraPixelUncertainty& um = rm.pixel_uncertainty[c];
    EXPECT_GE(rm.cameras[c].coverage, 0.3) << name;
    EXPECT_FALSE(HasWarning(rm, name, "corners cover only")) << name;
    EXPECT_TRUE(HasWarning(rm, name, kExtrapolated)) << name;
    EXPECT_GT(um.max_image_px, options.pixel_uncertainty.max_extrapolation_ratio * um.max_observed_px) << name;
    // Covering the image: no warning, the whole image within 1.5 x the observed region.
    const CameraPixelUncertainty& uw = rw.pixel_uncertainty[c];
    EXPECT_FALSE(HasWarning(rw, name, kExtrapolated)) << name;
    EXPECT_LT(uw.max_image_px, options.pixel_uncertainty.max_extrapolation_ratio * uw.max_observed_px) << name;
    EXPECT_LT(uw.max_image_px, uc.max_image_px) << name;
    // The summary's maxima.
    EXPECT_GE(rc.summary.max_pixel_sigma_px, uc.max_image_px);
    EXPECT_GE(rc.summary.max_pixel_sigma_observed_px, uc.max_observed_px);
  }
  // Switched off: figures without the warning.
  CalibrationOptions quiet = options;
  quiet.pixel_uncertainty.warn = false;
  const CalibrationResult rq = Calibrate(centre.target, centre.detections, quiet);
  EXPECT_FALSE(HasWarning(rq, rq.cameras[0].camera, kExtrapolated));
  EXPECT_NEAR(rq.pixel_uncertainty[0].max_image_px, rc.pixel_uncertainty[0].max_image_px, 1e-9);
  // No covariance: no figures.
  CalibrationOptions no_cov = options;
  no_cov.compute_covariance = false;
  EXPECT_TRUE(Calibrate(centre.target, centre.detections, no_cov).pixel_uncertainty.empty());
}

// Issue 16: where the distortion cannot be inverted anywhere on the grid the message says so, not "no
// covariance" (the covariance exists).
TEST(PixelUncertainty, ADistortionThatCannotBeInvertedIsNamedNotAMissingCovariance) {
  Camera cam;
  cam.name = "folded";
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 500;
  cam.cx = -5000;  // every pixel beyond the fold of k1 = -1 (r_d at most 0.385)
  cam.cy = 240;
  cam.distortion = {-1, 0, 0, 0, 0};
  const CameraPixelUncertainty u = ComputePixelUncertainty(cam, Matrix9d::Identity(), {});
  EXPECT_FALSE(u.valid);
  EXPECT_NE(u.BriefReport().find("the lens distortion cannot be inverted at any of the 825 grid pixels"),
            std::string::npos)
      << u.BriefReport();
  EXPECT_EQ(u.BriefReport().find("no covariance"), std::string::npos) << u.BriefReport();
  EXPECT_NE(CameraPixelUncertainty{}.BriefReport().find("(no covariance)"), std::string::npos);
}

TEST(PixelUncertainty, RegionNamesAndBadOptions) {
  EXPECT_EQ(ImageRegionName(Eigen::Vector2d(0, 0), 640, 480), "top-left corner");
  EXPECT_EQ(ImageRegionName(Eigen::Vector2d(639, 479), 640, 480), "bottom-right corner");
  EXPECT_EQ(ImageRegionName(Eigen::Vector2d(320, 0), 640, 480), "top edge");
  EXPECT_EQ(ImageRegionName(Eigen::Vector2d(0, 240), 640, 480), "left edge");
  EXPECT_EQ(ImageRegionName(Eigen::Vector2d(319.5, 239.5), 640, 480), "centre");
  EXPECT_EQ(ImageRegionName(Eigen::Vector2d(639, 0), 640, 480), "top-right corner");
  CalibrationOptions bad;
  bad.pixel_uncertainty.grid_cols = 1;
  EXPECT_NE(::legtrack::test::ErrorOf([&] { bad.Validate(); }).find("grid_cols"), std::string::npos);
  bad = CalibrationOptions{};
  bad.pixel_uncertainty.max_extrapolation_ratio = 1.0;
  EXPECT_NE(::legtrack::test::ErrorOf([&] { bad.Validate(); }).find("max_extrapolation_ratio"), std::string::npos);
  // A covariance of the principal point alone: the same sigma everywhere, sqrt(var_cx + var_cy).
  Camera camera;
  camera.name = "c";
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 500;
  camera.cx = 320;
  camera.cy = 240;
  camera.distortion = {-0.1, 0.05, 0, 0, 0};
  Matrix9d cov = Matrix9d::Zero();
  cov(2, 2) = 0.09;
  cov(3, 3) = 0.16;
  const CameraPixelUncertainty u = ComputePixelUncertainty(camera, cov, {{100, 100}, {500, 100}, {300, 400}});
  ASSERT_TRUE(u.valid && u.has_observed);
  EXPECT_NEAR(u.max_image_px, 0.5, 1e-9);
  EXPECT_NEAR(u.max_observed_px, 0.5, 1e-9);
  EXPECT_NEAR(u.principal_point_px, 0.5, 1e-9);
  EXPECT_NEAR(u.observed_hull_fraction, 0.5 * 400 * 300 / (640.0 * 480), 1e-6);
  EXPECT_EQ(PixelUncertaintyWarning(u, PixelUncertaintyOptions{}), "");
}

TEST(Calibration, TerminationNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({CalibrationTermination::kConverged, CalibrationTermination::kNoConvergence,
                                  CalibrationTermination::kFailure},
                                 CalibrationTerminationToString, StringToCalibrationTermination);
}

}  // namespace
}  // namespace legtrack
