// Rig comparison (calib/rig_compare.h): known perturbations of a ring rig are reported as they were
// made, a change of world frame is aligned away (a change of scale is not), and the executable's
// `compare` subcommand writes the report; a distortion difference is reported over the whole image
// and over the region the cameras observed, as computed by hand for a k2 change.
#include "calib/rig_compare.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>

#include "calib/detections.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/rig_io.h"
#include "sim/rig_generator.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

Rig Ring(int num_cameras = 4) {
  RingRigOptions o;
  o.num_cameras = num_cameras;
  o.image_width = 1280;
  o.image_height = 1024;
  return GenerateRingRig(o);
}

// The same cameras described in another world frame: X_new = new_from_old X_old.
Rig InOtherWorld(const Rig& rig, const Rigid3d& new_from_old) {
  Rig out = rig;
  for (Camera& c : out.cameras) c.cam_from_world = c.cam_from_world * new_from_old.Inverse();
  return out;
}

const Rigid3d kOtherWorld = Rigid3d::FromRotationVector(Eigen::Vector3d(0.3, -0.2, 1.1), Eigen::Vector3d(0.4, -2, 0.7));

TEST(CompareRigs, AnotherWorldFrameIsAlignedAway) {
  for (int n : {4, 2, 1}) {
    const Rig truth = Ring(n);
    const RigComparison c = CompareRigs(truth, InOtherWorld(truth, kOtherWorld));
    ASSERT_EQ(c.cameras.size(), static_cast<size_t>(n));
    EXPECT_TRUE(c.aligned);
    EXPECT_NE(c.alignment.find(n >= 3 ? "kabsch" : "mean rotation"), std::string::npos) << c.alignment;
    EXPECT_LT(c.max_centre_mm, 1e-6) << n;
    EXPECT_LT(c.max_rotation_deg, 1e-6) << n;
    EXPECT_EQ(c.max_focal_rel, 0);
    EXPECT_EQ(c.max_principal_px, 0);
    EXPECT_EQ(c.max_distortion_px, 0);
    // The alignment is the inverse of the change of frame.
    const Rigid3d expected = kOtherWorld.Inverse();
    EXPECT_LT((c.reference_from_estimate.rotation - expected.rotation).norm(), 1e-9);
    EXPECT_LT((c.reference_from_estimate.translation - expected.translation).norm(), 1e-9);
  }
  // Without the alignment the change of frame is what is reported.
  const Rig truth = Ring();
  RigComparisonOptions none;
  none.align = false;
  const RigComparison c = CompareRigs(truth, InOtherWorld(truth, kOtherWorld), none);
  EXPECT_FALSE(c.aligned);
  EXPECT_EQ(c.alignment, "none");
  EXPECT_GT(c.max_centre_mm, 100);
  EXPECT_NEAR(c.max_rotation_deg, kOtherWorld.RotationVector().norm() * 180 / M_PI, 1e-9);
}

TEST(CompareRigs, CollinearCameraCentresAreAlignedByTheMeanRotation) {
  // Three cameras of a ring moved onto one line: the centres leave the rotation about the line open
  // (FitRigidTransform reports rank 1), so the cameras' rotations decide it.
  Rig truth = Ring(3);
  for (int c = 0; c < 3; ++c) {
    Camera& cam = truth.cameras[c];
    const Eigen::Vector3d centre(-1.0 + c, 2.0 + 0.5 * c, 1.5);
    cam.cam_from_world.translation = -(cam.cam_from_world.rotation * centre);
  }
  const RigComparison c = CompareRigs(truth, InOtherWorld(truth, kOtherWorld));
  EXPECT_EQ(c.alignment, "mean rotation of 3 cameras");
  EXPECT_LT(c.max_centre_mm, 1e-6);
  EXPECT_LT(c.max_rotation_deg, 1e-6);
  EXPECT_LT((c.reference_from_estimate.rotation - kOtherWorld.Inverse().rotation).norm(), 1e-9);
  EXPECT_LT((c.reference_from_estimate.translation - kOtherWorld.Inverse().translation).norm(), 1e-9);
}

TEST(CompareRigs, ReportsTheIntrinsicErrorsAndOneCamerasRotationAsMade) {
  const Rig truth = Ring();
  Rig est = InOtherWorld(truth, kOtherWorld);
  Camera& cam = est.cameras[2];
  cam.fx *= 1.001;
  cam.fy *= 0.9995;
  cam.cx += 0.3;
  cam.cy -= 0.4;
  cam.distortion.k1 += 0.001;
  // Turn camera 2 by 0.05 degrees about its own centre: its centre stays, so the alignment (on the
  // centres) does not move.
  const Eigen::Vector3d centre = cam.CentreInWorld();
  cam.cam_from_world.rotation = ExpSO3(Eigen::Vector3d(0, 0.05 * M_PI / 180, 0)) * cam.cam_from_world.rotation;
  cam.cam_from_world.translation = -(cam.cam_from_world.rotation * centre);
  const RigComparison c = CompareRigs(truth, est);
  ASSERT_EQ(c.cameras.size(), 4u);
  const CameraComparison& e = c.cameras[2];
  EXPECT_EQ(e.camera, truth.cameras[2].name);
  EXPECT_NEAR(e.fx_rel, 0.001, 1e-12);
  EXPECT_NEAR(e.fy_rel, -0.0005, 1e-12);
  EXPECT_NEAR(e.FocalRel(), 0.001, 1e-12);
  EXPECT_NEAR(e.principal_px.x(), 0.3, 1e-9);
  EXPECT_NEAR(e.principal_px.y(), -0.4, 1e-9);
  EXPECT_NEAR(e.distortion(0), 0.001, 1e-12);
  EXPECT_EQ(e.distortion(1), 0);
  EXPECT_NEAR(e.rotation_deg, 0.05, 1e-9);
  EXPECT_LT(e.centre_mm.norm(), 1e-6);
  // k1 moves a point at normalised radius r by k1 r^3 (times f): at the image corner of a 1280x1024
  // camera with f ~ 1400 px, r ~ 0.58, so ~0.2 px for dk1 = 0.001.
  EXPECT_GT(e.distortion_px, 0.1);
  EXPECT_LT(e.distortion_px, 0.4);
  for (int k : {0, 1, 3}) {
    EXPECT_LT(c.cameras[k].rotation_deg, 1e-6);
    EXPECT_EQ(c.cameras[k].distortion_px, 0);
  }
  EXPECT_NEAR(c.max_focal_rel, 0.001, 1e-12);
  EXPECT_NEAR(c.max_principal_px, 0.5, 1e-9);
  EXPECT_NEAR(c.max_rotation_deg, 0.05, 1e-9);
}

TEST(CompareRigs, ScaleIsNotAlignedAway) {
  const Rig truth = Ring();
  Rig est = truth;
  for (Camera& c : est.cameras) c.cam_from_world.translation *= 1.01;  // every centre 1% farther out
  const RigComparison c = CompareRigs(truth, est);
  // The centres are 3.5 m from the ring centre (and at 1.3 m height): about 1% of 3.7 m.
  EXPECT_GT(c.max_centre_mm, 30);
  EXPECT_LT(c.max_centre_mm, 40);
  EXPECT_LT(c.max_rotation_deg, 1e-6);
}

TEST(CompareRigs, CamerasInOneRigOnlyAreListedAndNoCommonCameraIsAnError) {
  const Rig truth = Ring();
  Rig est = truth;
  est.cameras.erase(est.cameras.begin());
  est.cameras[0].name = "extra";
  const RigComparison c = CompareRigs(truth, est);
  EXPECT_EQ(c.cameras.size(), 2u);
  ASSERT_EQ(c.only_in_reference.size(), 2u);
  EXPECT_EQ(c.only_in_estimate, std::vector<std::string>{"extra"});
  EXPECT_NE(c.BriefReport().find("only in the estimate: extra"), std::string::npos) << c.BriefReport();

  Rig other = truth;
  for (Camera& cam : other.cameras) cam.name += "_x";
  const std::string message = test::ErrorOf([&] { CompareRigs(truth, other); });
  EXPECT_NE(message.find("no camera name in both rigs"), std::string::npos) << message;
  Rig resized = truth;
  resized.cameras[1].width = 640;
  const std::string size_message = test::ErrorOf([&] { CompareRigs(truth, resized); });
  EXPECT_NE(size_message.find(truth.cameras[1].name), std::string::npos) << size_message;
  EXPECT_NE(size_message.find("640x1024"), std::string::npos) << size_message;
}

// |displacement difference| of a change dk2 at pixel p of an undistorted camera: dk2 r^4 (x, y) in
// normalised coordinates, times the focal lengths.
double K2DisplacementPx(const Camera& c, double dk2, const Eigen::Vector2d& p) {
  const Eigen::Vector2d n((p.x() - c.cx) / c.fx, (p.y() - c.cy) / c.fy);
  const double r4 = n.squaredNorm() * n.squaredNorm();
  return dk2 * r4 * Eigen::Vector2d(c.fx * n.x(), c.fy * n.y()).norm();
}

// A k2 error seen only in the image centre: small over the observed box, large at the image corners.
TEST(CompareRigs, DistortionOverTheObservedRegionAndTheWholeImage) {
  Rig truth = Ring();
  for (Camera& cam : truth.cameras) cam.distortion = Distortion{};
  Rig est = truth;
  constexpr double kDk2 = 0.05;
  est.cameras[1].distortion.k2 += kDk2;
  const Camera& cam = truth.cameras[1];
  // Observed: a 10 px grid over a box of 400 x 300 px around the principal point.
  const Eigen::Vector2d lo(cam.cx - 200, cam.cy - 150), hi(cam.cx + 200, cam.cy + 150);
  std::vector<Eigen::Vector2d> box;
  for (double y = lo.y(); y <= hi.y() + 1e-9; y += 10) {
    for (double x = lo.x(); x <= hi.x() + 1e-9; x += 10) box.emplace_back(x, y);
  }
  RigComparisonOptions options;
  options.observed_pixels[cam.name] = box;
  const RigComparison c = CompareRigs(truth, est, options);
  ASSERT_EQ(c.cameras.size(), 4u);
  const CameraComparison& e = c.cameras[1];
  // Whole image: the largest at an image corner (the corner farthest from the principal point).
  double corner = 0;
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(cam.width - 0.5, -0.5),
                                  Eigen::Vector2d(-0.5, cam.height - 0.5),
                                  Eigen::Vector2d(cam.width - 0.5, cam.height - 0.5)}) {
    corner = std::max(corner, K2DisplacementPx(cam, kDk2, p));
  }
  EXPECT_NEAR(e.distortion_px, corner, 1e-9 * corner);
  EXPECT_NEAR(K2DisplacementPx(cam, kDk2, e.distortion_px_at), corner, 1e-9 * corner);
  EXPECT_TRUE(e.distortion_px_at.x() == -0.5 || e.distortion_px_at.x() == cam.width - 0.5);
  // Observed region: the largest at the box's corners, many times smaller.
  ASSERT_TRUE(e.has_observed);
  EXPECT_EQ(e.num_observed, static_cast<int>(box.size()));
  double box_corner = 0;
  for (const Eigen::Vector2d& p : {lo, hi, Eigen::Vector2d(lo.x(), hi.y()), Eigen::Vector2d(hi.x(), lo.y())}) {
    box_corner = std::max(box_corner, K2DisplacementPx(cam, kDk2, p));
  }
  EXPECT_NEAR(e.distortion_observed_px, box_corner, 1e-9 * box_corner);
  EXPECT_LT(e.distortion_observed_px, 0.2 * e.distortion_px);
  EXPECT_NEAR(e.observed_hull_fraction, 400.0 * 300 / (cam.width * cam.height), 1e-9);
  // Cameras without observed pixels get no observed figures; the maxima cover those with them.
  EXPECT_FALSE(c.cameras[0].has_observed);
  EXPECT_EQ(c.num_observed_cameras, 1);
  EXPECT_NEAR(c.max_distortion_observed_px, e.distortion_observed_px, 1e-12);
  EXPECT_NEAR(c.max_distortion_px, e.distortion_px, 1e-12);
  EXPECT_NE(c.BriefReport().find("over the observed region"), std::string::npos) << c.BriefReport();
  EXPECT_NE(c.BriefReport().find("over the whole image"), std::string::npos) << c.BriefReport();
  // Without observations the report names only the whole image.
  const RigComparison plain = CompareRigs(truth, est);
  EXPECT_EQ(plain.num_observed_cameras, 0);
  EXPECT_EQ(plain.BriefReport().find("observed"), std::string::npos) << plain.BriefReport();
}

TEST(CompareRigs, ObservedPixelsAreEveryDetectedCornerAndPoint) {
  Detections d;
  CameraDetections a;
  a.name = "a";
  FrameDetections f;
  f.frame = "000001";
  TagDetection tag;
  tag.corners = {Eigen::Vector2d(1, 2), Eigen::Vector2d(3, 4), Eigen::Vector2d(5, 6), Eigen::Vector2d(7, 8)};
  f.tags = {tag, tag};
  a.frames = {f, f};
  CameraDetections b;
  b.name = "b";
  FrameDetections g;
  g.frame = "000001";
  g.points = {PointDetection{0, Eigen::Vector2d(9, 10)}};
  b.frames = {g};
  d.cameras = {a, b};
  const auto observed = ObservedPixels(d);
  ASSERT_EQ(observed.size(), 2u);
  EXPECT_EQ(observed.at("a").size(), 16u);
  EXPECT_EQ(observed.at("a")[3], Eigen::Vector2d(7, 8));
  ASSERT_EQ(observed.at("b").size(), 1u);
  EXPECT_EQ(observed.at("b")[0], Eigen::Vector2d(9, 10));
}

int RunTool(const std::string& args, const fs::path& stderr_path) {
  return ::legtrack::test::RunTool("legtrack-calibrate", "--quiet " + args, stderr_path);
}

// Issue 16: a rig with a focal length of 1e300 was compared without complaint; now the file, its line
// and the field are named (exit 2), and no report is written.
TEST(CompareRigs, AnImplausibleRigIsNamedNotCompared) {
  const fs::path dir = test::TempDir("compare_implausible");
  const Rig truth = Ring();
  WriteRig(dir / "truth.yaml", truth);
  std::string text = test::ReadBytes(dir / "truth.yaml");
  const size_t k = text.find("K: [");
  ASSERT_NE(k, std::string::npos);
  text.replace(k, text.find(',', k) - k, "K: [1e300");
  test::WriteBytes(dir / "huge.yaml", text);
  const int code = RunTool("compare " + (dir / "truth.yaml").string() + " " + (dir / "huge.yaml").string() + " --out " +
                               (dir / "report.yaml").string(),
                           dir / "err.txt");
  if (code == -2) GTEST_SKIP() << "legtrack-calibrate not built";
  EXPECT_EQ(code, kExitInputError);
  const std::string error = test::ReadBytes(dir / "err.txt");
  EXPECT_NE(error.find((dir / "huge.yaml").string() + ":"), std::string::npos) << error;
  EXPECT_NE(error.find("(key 'cameras[0].K'): fx = 1e+300 px is implausible"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(dir / "report.yaml"));
}

TEST(CompareRigs, ExecutableWritesTheReport) {
  const fs::path dir = test::TempDir("compare_cli");
  const Rig truth = Ring();
  Rig est = InOtherWorld(truth, kOtherWorld);
  est.cameras[1].fx *= 1.002;
  est.cameras[1].fy *= 1.002;
  WriteRig(dir / "truth.yaml", truth);
  WriteRig(dir / "est.yaml", est);
  const fs::path report = dir / "report.yaml";
  ASSERT_EQ(RunTool("compare " + (dir / "truth.yaml").string() + " " + (dir / "est.yaml").string() + " --out " +
                        report.string(),
                    dir / "err.txt"),
            0)
      << test::ReadBytes(dir / "err.txt");
  const YAML::Node y = YAML::LoadFile(report.string());
  EXPECT_EQ(y["alignment"].as<std::string>(), "kabsch on 4 camera centres");
  ASSERT_EQ(y["cameras"].size(), 4u);
  EXPECT_EQ(y["cameras"][1]["name"].as<std::string>(), truth.cameras[1].name);
  EXPECT_NEAR(y["cameras"][1]["focal_percent"][0].as<double>(), 0.2, 1e-9);
  EXPECT_NEAR(y["max"]["focal_percent"].as<double>(), 0.2, 1e-9);
  EXPECT_LT(y["max"]["centre_mm"].as<double>(), 1e-6);
  EXPECT_EQ(y["max"]["distortion_image_px"].as<double>(), 0);
  EXPECT_FALSE(y["max"]["distortion_observed_px"]);
  // With the calibration's detections: the distortion over the observed region too, per camera.
  est.cameras[1].distortion.k2 += 0.05;
  WriteRig(dir / "est.yaml", est);
  Detections detections;
  CameraDetections seen;
  seen.name = truth.cameras[1].name;
  seen.image_width = truth.cameras[1].width;
  seen.image_height = truth.cameras[1].height;
  FrameDetections frame;
  frame.frame = "000001";
  frame.image = seen.name + "/000001.png";
  TagDetection tag;
  const Eigen::Vector2d c(truth.cameras[1].cx, truth.cameras[1].cy);
  tag.corners = {c + Eigen::Vector2d(-100, 80), c + Eigen::Vector2d(100, 80), c + Eigen::Vector2d(100, -80),
                 c + Eigen::Vector2d(-100, -80)};
  frame.tags = {tag};
  seen.frames = {frame};
  detections.cameras = {seen};
  WriteDetections(dir / "detections", detections);
  ASSERT_EQ(RunTool("compare " + (dir / "truth.yaml").string() + " " + (dir / "est.yaml").string() + " --out " +
                        report.string() + " --detections " + (dir / "detections").string(),
                    dir / "err.txt"),
            0)
      << test::ReadBytes(dir / "err.txt");
  const YAML::Node z = YAML::LoadFile(report.string());
  const YAML::Node cam1 = z["cameras"][1];
  const double image_px = cam1["distortion_image_px"].as<double>();
  const double observed_px = cam1["distortion_observed_px"].as<double>();
  EXPECT_EQ(cam1["observed_pixels"].as<int>(), 4);
  EXPECT_GT(image_px, 10 * observed_px);
  EXPECT_GT(observed_px, 0);
  EXPECT_NEAR(z["max"]["distortion_observed_px"].as<double>(), observed_px, 1e-12);
  EXPECT_FALSE(z["cameras"][0]["distortion_observed_px"]);
  // A missing file is an error naming it, and no report is written.
  const fs::path none = dir / "none.yaml";
  EXPECT_NE(RunTool("compare " + (dir / "truth.yaml").string() + " " + (dir / "missing.yaml").string() +
                        " --out " + none.string(),
                    dir / "err2.txt"),
            0);
  EXPECT_NE(test::ReadBytes(dir / "err2.txt").find("missing.yaml"), std::string::npos) << test::ReadBytes(dir / "err2.txt");
  EXPECT_FALSE(fs::exists(none));
}

}  // namespace
}  // namespace legtrack
