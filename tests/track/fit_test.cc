// The fit stage's first pose (track/first_pose.h, track/fit_stage.h) on small simulated sessions the
// test makes itself (the `small` preset: 4 cameras at 320x240, a coarse subject, walking): the pose
// found with no help against the session's truth, clean and with 25% noise; the outputs; tracking
// started from the found pose; and bad input refused before anything is written.
#include "track/fit_stage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/rig_io.h"
#include "core/yaml_io.h"
#include "model/motion_io.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "track/region_score.h"
#include "track/track_stage.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

fs::path SimulateSmall(const std::string& name, DisturbancePreset disturbance, int frames) {
  const fs::path session = test::TempDir(name) / "session";
  ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kSmall);
  s.num_frames = frames;
  s.disturbances = ScenarioOptions::DefaultDisturbances(disturbance);
  s.outputs.calibration = false;
  s.outputs.markers = false;
  s.outputs.scan = false;
  s.outputs.preview = false;
  s.outputs.truth_buffers = false;
  SimulateRunOptions run;
  run.progress.mode = ProgressOptions::Mode::kNever;
  SimulateSession(s, session, run);
  return session;
}

FitRequest Request(const fs::path& session, const fs::path& out) {
  FitRequest r;
  r.session = session;
  r.rig = session / "rig.yaml";
  r.model = session / "truth" / "subject.yaml";
  r.out = out;
  r.first_pose.num_threads = 2;
  r.first_pose.tracker.num_threads = 2;
  return r;
}

// The found pose against the truth of frame 0: pelvis position (m), the pelvis's rotation (deg) and
// every joint's error (deg).
struct PoseErrors {
  double pelvis = 0.0, rotation = 0.0;
  JointAngles joints = JointAngles::Zero();
};
PoseErrors ErrorsAgainstTruth(const fs::path& session, const LegPose& found) {
  const LegPose truth = ReadMotionCsv(session / "truth" / "angles.csv").poses[0];
  PoseErrors e;
  e.pelvis = (found.world_from_pelvis.translation - truth.world_from_pelvis.translation).norm();
  e.rotation = LogSO3(found.world_from_pelvis.rotation * truth.world_from_pelvis.rotation.transpose()).norm() / kDeg;
  e.joints = (found.angles - truth.angles).cwiseAbs() / kDeg;
  return e;
}

// The heading (about world z, deg) and the tilt of the pelvis's vertical axis from the world's (deg).
double Heading(const LegPose& p) {
  const Eigen::Matrix3d& R = p.world_from_pelvis.rotation;
  return std::atan2(R(1, 0), R(0, 0)) / kDeg;
}
double Tilt(const LegPose& p) { return std::acos(std::clamp(p.world_from_pelvis.rotation(2, 2), -1.0, 1.0)) / kDeg; }

// Within the 2 cm and 5 degrees: the pelvis position, its orientation, hip flexion and the
// knees (every joint's error is printed: hip rotation and subtalar, which the silhouette constrains
// least, are reported in docs/VALIDATION.md, not asserted).
void ExpectNearTruth(const fs::path& session, const FitSummary& s) {
  const LegPose truth = ReadMotionCsv(session / "truth" / "angles.csv").poses[0];
  const PoseErrors e = ErrorsAgainstTruth(session, s.first_pose.pose);
  std::cout << s.BriefReport() << "\n  against the truth: pelvis " << e.pelvis * 100 << " cm, rotation " << e.rotation
            << " deg (heading " << Heading(s.first_pose.pose) - Heading(truth) << ", truth's tilt " << Tilt(truth)
            << "), joints (deg) " << e.joints.transpose() << "\n";
  EXPECT_LT(e.pelvis, 0.02);
  EXPECT_LT(e.rotation, 5.0);
  for (int j : {kHipFlexionR, kHipFlexionL, kKneeAngleR, kKneeAngleL}) EXPECT_LT(e.joints(j), 5.0) << kJointNames[j];
}

TEST(FirstPose, FoundWithoutHelpOnACleanSessionNearTheTruthAndTrackingStartsFromIt) {
  const fs::path session = SimulateSmall("clean", DisturbancePreset::kClean, 3);
  const fs::path out = test::OutputPath("fit");
  const FitSummary s = RunFit(Request(session, out));
  ExpectNearTruth(session, s);
  EXPECT_EQ(s.frame, 0);
  // The outputs: the pose file (the tracker's --init), the summary with every camera and candidate,
  // one picture per camera.
  const PoseFile pose = ReadPoseYaml(out / "pose.yaml");
  EXPECT_EQ(pose.frame, 0);
  EXPECT_LT((pose.pose.world_from_pelvis.translation - s.first_pose.pose.world_from_pelvis.translation).norm(), 1e-9);
  const std::string yaml = test::ReadBytes(out / "fit.yaml");
  for (const char* key : {"program: legtrack", "floor_search:", "silhouette_iou:", "candidates:", "chosen: true",
                          "cam4:"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key;
  }
  for (const char* c : {"cam1", "cam2", "cam3", "cam4"}) EXPECT_TRUE(fs::exists(out / "overlays" / (std::string(c) + ".png"))) << c;
  ASSERT_EQ(s.first_pose.cameras.size(), 4u);
  for (const FirstPoseCamera& c : s.first_pose.cameras) {
    EXPECT_TRUE(c.used) << c.note;
    EXPECT_GT(c.iou, 0.8);  // 0.88-0.95 here: Phi also takes in some of the trunk above the waist cut
    EXPECT_GT(c.confidence, 0.6);
  }
  EXPECT_EQ(s.first_pose.candidates.size(), 12u * 8u);  // 12 headings x 8 gait phases
  // Tracking from the found pose alone (legtrack-track --init <fit>/pose.yaml, no prior).
  TrackRequest track;
  track.session = session;
  track.rig = session / "rig.yaml";
  track.model = session / "truth" / "subject.yaml";
  track.init = out / "pose.yaml";
  track.out = test::OutputPath("track");
  track.tracker.use_prior = false;
  track.tracker.num_threads = 2;
  track.overlay_every = 0;
  track.overlay_video = false;
  track.progress.mode = ProgressOptions::Mode::kNever;
  const TrackSummary t = RunTrack(track);
  EXPECT_EQ(t.frames, 3);
  EXPECT_EQ(t.lost_frames, 0) << t.BriefReport();
  const Motion tracked = ReadMotionCsv(track.out / "angles.csv");
  const Motion truth = ReadMotionCsv(session / "truth" / "angles.csv");
  for (size_t i = 0; i < tracked.NumFrames(); ++i) {
    EXPECT_LT((tracked.poses[i].world_from_pelvis.translation - truth.poses[i].world_from_pelvis.translation).norm(), 0.02);
    for (int j : {kKneeAngleR, kKneeAngleL}) EXPECT_LT(std::abs(tracked.poses[i].angles(j) - truth.poses[i].angles(j)), 5 * kDeg);
  }
}

TEST(FirstPose, FoundWithoutHelpOnANoisySessionNearTheTruth) {
  const fs::path session = SimulateSmall("noisy", DisturbancePreset::kNoise25, 1);
  const FitSummary s = RunFit(Request(session, test::OutputPath("fit")));
  ExpectNearTruth(session, s);
}

// Runs `request` expecting an InputError containing `expected`, and nothing written at its output.
void ExpectRefused(const FitRequest& request, const std::string& expected) {
  test::ExpectRefusedLeavingNothing([&] { RunFit(request); }, request.out, expected);
}

TEST(FirstPose, BadInputIsRefusedBeforeAnythingIsWritten) {
  const fs::path session = SimulateSmall("bad", DisturbancePreset::kClean, 1);
  const fs::path dir = test::TempDir("inputs");
  // A rig without the session's cam3.
  Rig rig = ReadRig(session / "rig.yaml");
  rig.cameras.erase(rig.cameras.begin() + 2);
  rig.summary.clear();
  WriteRig(dir / "rig_without_cam3.yaml", rig);
  FitRequest r = Request(session, dir / "out1");
  r.rig = dir / "rig_without_cam3.yaml";
  ExpectRefused(r, "cam3");
  // A session with no frames.
  const fs::path empty = dir / "empty";
  fs::create_directories(empty);
  fs::copy_file(session / "session.yaml", empty / "session.yaml");
  for (const char* c : {"cam1", "cam2", "cam3", "cam4"}) fs::create_directories(empty / c);
  r = Request(empty, dir / "out2");
  r.rig = session / "rig.yaml";
  ExpectRefused(r, "no frames");
  // A frame the session does not have.
  r = Request(session, dir / "out3");
  r.frame = 7;
  ExpectRefused(r, "--frame 7");
  // Only one camera.
  r = Request(session, dir / "out4");
  r.cameras = {"cam2"};
  ExpectRefused(r, "has images of 1 camera");
  // A bad option, named.
  r = Request(session, dir / "out5");
  r.first_pose.headings = 1;
  ExpectRefused(r, "FirstPoseOptions.headings = 1");
}

TEST(FirstPoseTool, WritesThePoseTheTrackerReadsAndExitsTwoOnBadInput) {
  const fs::path session = SimulateSmall("tool", DisturbancePreset::kClean, 1);
  const fs::path dir = test::TempDir("run");
  const std::string base = "--session " + session.string() + " --rig " + (session / "rig.yaml").string() +
                           " --model " + (session / "truth" / "subject.yaml").string() + " --quiet";
  ASSERT_EQ(test::RunTool("legtrack-fit", base + " --posture walking --frame 0 --out " + (dir / "fit").string(),
                          dir / "stderr.txt"),
            0)
      << test::ReadBytes(dir / "stderr.txt");
  EXPECT_TRUE(fs::exists(dir / "fit" / "pose.yaml"));
  EXPECT_EQ(test::RunTool("legtrack-fit", base + " --posture sitting --out " + (dir / "bad").string(), dir / "e1.txt"), 2);
  EXPECT_NE(test::ReadBytes(dir / "e1.txt").find("sitting"), std::string::npos) << test::ReadBytes(dir / "e1.txt");
  EXPECT_FALSE(fs::exists(dir / "bad"));
}

TEST(RegionScore, TheIntegralHistogramGivesTheBoxCountsAndTheDistanceSeparatesRegions) {
  // Two colours beside each other: dark (the suit) in [10, 20)^2, light elsewhere, 640 x 480.
  ImageU8 image(640, 480, 3, 200);
  for (int y = 100; y < 200; ++y) {
    for (int x = 100; x < 200; ++x) {
      for (int c = 0; c < 3; ++c) image.Pixel(x, y)[c] = static_cast<std::uint8_t>(30 + (x + y) % 5);
    }
  }
  internal::IntegralHistogram table;
  table.Set(image);
  EXPECT_EQ(table.scale(), 1);
  const internal::RegionHistogram inside = table.Histogram({100, 100, 200, 200});
  EXPECT_EQ(inside.count, 100.0 * 100.0);
  EXPECT_EQ(inside.bins[0], 100.0 * 100.0);  // every channel below 85
  EXPECT_EQ(table.Histogram({-5, -5, 700, 700}).count, 640.0 * 480.0);  // clipped to the image
  const internal::RegionHistogram beside = table.Histogram({200, 100, 300, 200});
  EXPECT_EQ(beside.bins[26], 100.0 * 100.0);
  EXPECT_GT(internal::RegionContrast(inside, beside), 0.99);
  EXPECT_LT(internal::RegionContrast(beside, table.Histogram({300, 100, 400, 200})), 0.01);
  // A half-covered box lies between.
  const double half = internal::RegionContrast(table.Histogram({150, 100, 250, 200}), beside);
  EXPECT_GT(half, 0.2);
  EXPECT_LT(half, 0.8);
  // Taller images are tabled at a whole fraction of their size: 1920 rows at 1/4.
  internal::IntegralHistogram big;
  big.Set(ImageU8(1080, 1920, 3, 0));
  EXPECT_EQ(big.scale(), 4);
  EXPECT_EQ(big.Histogram({0, 0, 1080, 1920}).count, 270.0 * 480.0);
  // The mask's histograms.
  ImageU8 mask(640, 480, 1, 0);
  for (int y = 100; y < 200; ++y) {
    for (int x = 100; x < 200; ++x) mask.Pixel(x, y)[0] = 255;
  }
  internal::RegionHistogram in_mask, out_mask;
  internal::MaskRegionHistograms(image, mask, {50, 50, 250, 250}, &in_mask, &out_mask);
  EXPECT_EQ(in_mask.count, 100.0 * 100.0);
  EXPECT_EQ(out_mask.count, 200.0 * 200.0 - 100.0 * 100.0);
  EXPECT_GT(internal::RegionContrast(in_mask, out_mask), 0.99);
}

}  // namespace
}  // namespace legtrack
