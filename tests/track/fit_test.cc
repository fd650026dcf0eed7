// The fit stage (track/fit_stage.h) on small simulated sessions the test makes itself (the `small`
// preset: 4 cameras at 320x240, a coarse subject, walking): the first pose (track/first_pose.h) found
// with no help against the session's truth, clean and with 25% noise; the outputs; tracking started
// from the found pose; the model's routes (track/fit_model.h: the session's simulated static marker
// trial against the truth model, the tracker reading the written model; the generated model for a
// height); and bad input (bad routes, static trials that move, sit, stand on one leg or lack a
// marker) refused before anything is written.
#include "track/fit_stage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "capture/trc.h"
#include "core/rig_io.h"
#include "core/yaml_io.h"
#include "model/kinematics.h"
#include "model/model_io.h"
#include "model/motion_io.h"
#include "model/shaped_model.h"
#include "model/model_generator.h"
#include "sim/scan.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/capture/simulated_trials.h"
#include "tests/test_util.h"
#include "tests/track/simulated_sessions.h"
#include "track/region_score.h"
#include "track/track_inputs.h"
#include "track/track_stage.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

fs::path SimulateSmall(const std::string& name, DisturbancePreset disturbance, int frames, bool markers = false,
                       const std::vector<std::string>& person_hidden_from = {}) {
  const fs::path session = test::TempDir(name) / "session";
  ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kSmall);
  s.num_frames = frames;
  s.disturbances = ScenarioOptions::DefaultDisturbances(disturbance);
  if (!person_hidden_from.empty()) {
    s.disturbances.dropout.cameras = person_hidden_from;
    s.disturbances.dropout.begin_fraction = 0.0;
    s.disturbances.dropout.end_fraction = 1.0;
  }
  test::KeepImagesAndTruthOnly(&s);
  s.outputs.markers = markers;
  test::SimulateQuietly(s, session);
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
  for (const char* key : {"program: legtrack", "floor_search:", "silhouette_iou:", "people_detected:", "candidates:", "chosen: true",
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

// The person invisible to one camera in the searched frame (the scene without the subject there): the
// first pose is still found from the other three, and the fit names that camera in a warning (in the
// summary and warnings.txt) instead of failing or trusting it.
TEST(FirstPose, NoPersonInOneCameraIsNamedInAWarningAndThePoseFoundFromTheOthers) {
  const fs::path session = SimulateSmall("no_person", DisturbancePreset::kClean, 1, false, {"cam2"});
  const fs::path out = test::OutputPath("fit_no_person");
  const FitSummary s = RunFit(Request(session, out));
  ExpectNearTruth(session, s);
  ASSERT_EQ(s.first_pose.cameras.size(), 4u);
  EXPECT_LT(s.first_pose.cameras[1].confidence, 0.3);
  for (int c : {0, 2, 3}) EXPECT_GT(s.first_pose.cameras[c].confidence, 0.6) << c;
  bool named = false;
  for (const std::string& w : s.first_pose.warnings) named = named || w.rfind("cam2:", 0) == 0;
  EXPECT_TRUE(named) << "no warning names cam2";
  const std::string warnings = test::ReadBytes(out / "warnings.txt");
  EXPECT_NE(warnings.find("cam2: the image supports little of the found pose's contour"), std::string::npos) << warnings;
  EXPECT_EQ(warnings.find("cam1:"), std::string::npos) << warnings;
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

// The static route's request: the session's simulated static trial (markers/static.trc, Plug-in Gait
// names), with or without the session.
FitRequest StaticRequest(const fs::path& session, const fs::path& out, bool with_session) {
  FitRequest r = Request(session, out);
  r.model.clear();
  r.static_trial = session / "markers" / "static.trc";
  if (!with_session) {
    r.session.clear();
    r.rig.clear();
  }
  return r;
}

TEST(FitModel, FromTheStaticTrialNearTheTruthWithItsResidualsAndTheTrackerReadsIt) {
  const fs::path session = SimulateSmall("static", DisturbancePreset::kClean, 2, /*markers=*/true);
  const fs::path out = test::OutputPath("fit_static");
  const FitSummary s = RunFit(StaticRequest(session, out, /*with_session=*/true));
  std::cout << s.BriefReport() << "\n";
  EXPECT_EQ(s.route, ModelRoute::kStatic);
  // The scaling's lengths against the truth model (the markers sit on its skin, with soft-tissue
  // noise; knee and ankle widths default, as the TRC carries none). Harrington's hip centre sits
  // about 1.5 cm above the generated pelvis's (thigh +1.4-1.5 cm here); the foot is the heel to toe
  // marker distance (the scaling's foot length: the toe marker sits at three quarters of the foot).
  const LegModel truth_model = ReadLegModel(session / "truth" / "subject.yaml");
  const SegmentLengths truth = SegmentLengthsOf(truth_model);
  std::cout << "  truth: thigh " << truth.thigh_r << " / " << truth.thigh_l << ", shank " << truth.shank_r << " / "
            << truth.shank_l << ", hip width " << truth.hip_width << "\n";
  EXPECT_NEAR(s.lengths.thigh_r, truth.thigh_r, 0.02);
  EXPECT_NEAR(s.lengths.thigh_l, truth.thigh_l, 0.02);
  EXPECT_NEAR(s.lengths.shank_r, truth.shank_r, 0.01);
  EXPECT_NEAR(s.lengths.shank_l, truth.shank_l, 0.01);
  EXPECT_NEAR(s.lengths.hip_width, truth.hip_width, 0.02);
  {
    LegState state(truth_model);
    UpdateKinematics(truth_model, truth_model.StandingPose(), &state);
    const Eigen::Vector3d heel = MarkerInWorld(truth_model, state, truth_model.MarkerIndex("RHEE"));
    const Eigen::Vector3d toe = MarkerInWorld(truth_model, state, truth_model.MarkerIndex("RTOE"));
    EXPECT_NEAR(s.lengths.foot_r, (toe - heel).head<2>().norm(), 0.005);
  }
  ASSERT_TRUE(s.scaling.has_value());
  EXPECT_LT(s.scaling->static_rms_error, 0.01);
  EXPECT_EQ(s.scaling->marker_set, "plug_in_gait");
  // The outputs: the model (YAML + PLY), fit.yaml with the route, lengths and residuals, the pose, and
  // the warning that the girths are for the default mass.
  EXPECT_TRUE(fs::exists(out / "subject.ply"));
  const LegModel written = ReadLegModel(out / "subject.yaml");
  EXPECT_NEAR(SegmentLengthsOf(written).thigh_r, s.lengths.thigh_r, 1e-6);
  const std::string yaml = test::ReadBytes(out / "fit.yaml");
  for (const char* key : {"route: static", "lengths:", "static_rms_error:", "static_max_error:", "landmark_rms_error:",
                          "hip_centre_method: harrington2007", "mass_source: default", "leg_straightness_r:",
                          "girth:", "candidates:"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key;
  }
  EXPECT_NE(test::ReadBytes(out / "warnings.txt").find("no body mass"), std::string::npos);
  ASSERT_TRUE(fs::exists(out / "pose.yaml"));
  // legtrack-track takes the written model and pose as they are.
  TrackRequest track;
  track.session = session;
  track.rig = session / "rig.yaml";
  track.model = out / "subject.yaml";
  track.init = out / "pose.yaml";
  track.out = test::OutputPath("track_static");
  track.tracker.use_prior = false;
  track.tracker.num_threads = 2;
  track.overlay_every = 0;
  track.overlay_video = false;
  track.progress.mode = ProgressOptions::Mode::kNever;
  const TrackSummary t = RunTrack(track);
  EXPECT_EQ(t.frames, 2);
  EXPECT_EQ(t.lost_frames, 0) << t.BriefReport();
  // Without the session only the model: no pose, no overlays.
  const fs::path model_only = test::OutputPath("fit_model_only");
  const FitSummary m = RunFit(StaticRequest(session, model_only, /*with_session=*/false));
  EXPECT_FALSE(m.has_pose);
  EXPECT_NEAR(m.lengths.shank_l, s.lengths.shank_l, 1e-9);
  EXPECT_TRUE(fs::exists(model_only / "subject.yaml"));
  EXPECT_TRUE(fs::exists(model_only / "fit.yaml"));
  EXPECT_FALSE(fs::exists(model_only / "pose.yaml"));
  EXPECT_FALSE(fs::exists(model_only / "overlays"));
  EXPECT_EQ(test::ReadBytes(model_only / "fit.yaml").find("\ncandidates:"), std::string::npos);
}

// --refine-shape through the stage: a given model with every length 6% long, refined from frame 0's
// images of the session; the written model's thigh and shank are nearer the truth, fit.yaml holds the
// shape fit, the first pose is found again for the refined model; without a session it is refused.
TEST(FitModel, RefineShapeBringsAModelSixPercentLongNearerTheSubject) {
  const fs::path session = SimulateSmall("refine_shape", DisturbancePreset::kClean, 1);
  const LegModel truth = ReadLegModel(session / "truth" / "subject.yaml");
  Eigen::VectorXd shape = truth.reference_shape();
  for (int i = 0; i < shape.size(); i += 2) shape(i) *= 1.06;  // [length, girth] per segment
  const fs::path dir = test::TempDir("refine");
  WriteLegModel(dir / "long.yaml", LegModel::FromDefinition(DefinitionWithShape(truth, shape, "long")));
  FitRequest r = Request(session, dir / "fit");
  r.model = dir / "long.yaml";
  r.refine_shape = true;
  const FitSummary s = RunFit(r);
  ASSERT_TRUE(s.shape.has_value());
  EXPECT_TRUE(s.shape_kept);  // the overlap with the segmentation did not fall (shape_fit_max_iou_drop)
  const SegmentLengths t = SegmentLengthsOf(truth);
  const SegmentLengths start = SegmentLengthsOf(ReadLegModel(dir / "long.yaml"));
  const SegmentLengths fitted = SegmentLengthsOf(ReadLegModel(r.out / "subject.yaml"));
  for (const auto& [f, b, truth_value, name] :
       {std::tuple{fitted.thigh_r, start.thigh_r, t.thigh_r, "thigh_r"}, std::tuple{fitted.shank_r, start.shank_r, t.shank_r, "shank_r"},
        std::tuple{fitted.thigh_l, start.thigh_l, t.thigh_l, "thigh_l"}, std::tuple{fitted.shank_l, start.shank_l, t.shank_l, "shank_l"}}) {
    const double before = std::abs(b / truth_value - 1.0), after = std::abs(f / truth_value - 1.0);
    std::cout << name << ": start " << 100 * before << "%, refined " << 100 * after << "% off\n";
    EXPECT_LT(after, 0.5 * before) << name;
  }
  EXPECT_NEAR(fitted.thigh_r, s.lengths.thigh_r, 1e-9);
  const std::string yaml = test::ReadBytes(r.out / "fit.yaml");
  for (const char* key : {"shape_from_images:", "kept: true", "iou_after:", "thigh_r.length:", "shape refined from frame 0"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key;
  }
  EXPECT_TRUE(fs::exists(r.out / "pose.yaml"));
  FitRequest bad = r;
  bad.session.clear();
  bad.rig.clear();
  bad.out = dir / "no_session";
  test::ExpectRefusedLeavingNothing([&] { RunFit(bad); }, bad.out, "refine_shape");
}

TEST(FitModel, TheGeneratedModelIsSizedByTheHeightAndItsGirthsByTheMass) {
  const FittedModel light = GenericModelForHeight(1.80, 60.0);
  const FittedModel heavy = GenericModelForHeight(1.80, 90.0);
  const SegmentLengths l = SegmentLengthsOf(*light.model);
  EXPECT_NEAR(l.thigh_r, 0.245 * 1.80, 1e-9);  // Drillis & Contini (model/anthropometry.h)
  EXPECT_NEAR(l.shank_l, 0.246 * 1.80, 1e-9);
  EXPECT_NEAR(l.hip_width, 0.52 * 0.191 * 1.80, 1e-9);
  const int thigh = light.model->SegmentIndex("thigh_r");
  EXPECT_NEAR(heavy.model->definition().segments[thigh].scaling->girth / light.model->definition().segments[thigh].scaling->girth,
              std::sqrt(90.0 / 60.0), 1e-9);
  EXPECT_EQ(light.mass_source, "--mass");
  EXPECT_TRUE(light.warnings.empty());
  const FittedModel unknown_mass = GenericModelForHeight(1.80, 0.0);
  EXPECT_EQ(unknown_mass.mass, 70.0);
  ASSERT_EQ(unknown_mass.warnings.size(), 1u);
  EXPECT_NE(unknown_mass.warnings[0].find("no body mass"), std::string::npos);
}

// A full disk while the model is written: the error names the file, and nothing is left (no
// "<out>.partial" either).
TEST(FitModel, AFullDiskLeavesNothingOfTheStaticRoutesOutput) {
  const fs::path session = SimulateSmall("full_disk", DisturbancePreset::kClean, 1, /*markers=*/true);
  const fs::path dir = test::TempDir("full");
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/false, [&] {
    const std::string error = test::ErrorOf([&] { RunFit(StaticRequest(session, dir / "fit", false)); });
    if (error.find("subject.ply: writing failed") == std::string::npos) return 1;
    return fs::is_empty(dir) ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

// `recording` with every frame at one pose of `model` (a static trial in that pose), or walking.
MarkerRecording StaticTrialInPose(const LegModel& model, const JointAngles& angles) {
  Motion motion;
  motion.sample_rate = 60;
  for (int f = 0; f < 60; ++f) {
    LegPose pose = model.StandingPose();
    pose.angles = angles;
    motion.poses.push_back(pose);
    motion.times.push_back(f / 60.0);
  }
  return test::SimulateMarkers(model, motion, "posed.trc");
}

// The recording without one marker.
MarkerRecording WithoutMarker(const MarkerRecording& rec, const std::string& name) {
  std::vector<std::string> names;
  for (const std::string& n : rec.marker_names()) {
    if (n != name) names.push_back(n);
  }
  MarkerRecording out(names, rec.frame_rate(), rec.NumFrames(), rec.source());
  for (int f = 0; f < rec.NumFrames(); ++f) {
    out.SetTime(f, rec.Time(f));
    for (size_t m = 0; m < names.size(); ++m) out.SetPosition(f, static_cast<int>(m), rec.Position(f, rec.MarkerIndex(names[m])));
  }
  return out;
}

TEST(FitModel, BadRoutesAndBadStaticTrialsAreRefusedBeforeAnythingIsWritten) {
  const fs::path session = SimulateSmall("bad_static", DisturbancePreset::kClean, 1, /*markers=*/true);
  const fs::path dir = test::TempDir("static_inputs");
  const LegModel truth = ReadLegModel(session / "truth" / "subject.yaml");
  // Both --model and --static: which to drop.
  FitRequest r = StaticRequest(session, dir / "o1", true);
  r.model = session / "truth" / "subject.yaml";
  ExpectRefused(r, "drop --model to fit the model from the static trial, or drop --static");
  // No route at all.
  r = StaticRequest(session, dir / "o2", true);
  r.static_trial.clear();
  ExpectRefused(r, "no subject model");
  // A height out of range (centimetres), and a height beside the static trial.
  r = Request(session, dir / "o3");
  r.model.clear();
  r.height = 175;
  ExpectRefused(r, "FitRequest.height = 175: must be a standing height in (0.5, 2.5) m (it reads as centimetres");
  r = StaticRequest(session, dir / "o4", false);
  r.height = 1.75;
  ExpectRefused(r, "drop --height");
  // A scan that is not there (the route's own refusals: FitModel.TheScanRouteWritesTheScannedSubjectsModelAndItsPicture);
  // a given model without a session has nothing to fit.
  r = StaticRequest(session, dir / "o5", false);
  r.static_trial.clear();
  r.scan = dir / "scan.ply";
  ExpectRefused(r, "scan.ply: no such scan file");
  r = Request(session, dir / "o6");
  r.session.clear();
  r.rig.clear();
  ExpectRefused(r, "leaves nothing to fit");
  // A walking trial given as the static one.
  Motion walk = test::NoiseFreeMotion(MotionKind::kWalking, truth);
  WriteTrc(dir / "walk.trc", test::SimulateMarkers(truth, walk, "walk.trc"));
  r = StaticRequest(session, dir / "o7", false);
  r.static_trial = dir / "walk.trc";
  ExpectRefused(r, "walk.trc: is not a static trial: its markers travel");
  // Sitting (hips and knees at 90 degrees) and standing on the left leg (right hip 45, knee 90).
  JointAngles sitting = JointAngles::Zero();
  sitting(kHipFlexionR) = sitting(kHipFlexionL) = 90 * kDeg;
  sitting(kKneeAngleR) = sitting(kKneeAngleL) = 90 * kDeg;
  WriteTrc(dir / "sitting.trc", StaticTrialInPose(truth, sitting));
  r.static_trial = dir / "sitting.trc";
  ExpectRefused(r, "sitting.trc: is not a standing trial");
  JointAngles one_leg = JointAngles::Zero();
  one_leg(kHipFlexionR) = 45 * kDeg;
  one_leg(kKneeAngleR) = 90 * kDeg;
  WriteTrc(dir / "one_leg.trc", StaticTrialInPose(truth, one_leg));
  r.static_trial = dir / "one_leg.trc";
  ExpectRefused(r, "one_leg.trc: is not a standing trial: the right ASIS");
  // The static trial without a marker the set needs (the right lateral knee).
  WriteTrc(dir / "no_rkne.trc", WithoutMarker(ReadTrc(session / "markers" / "static.trc"), "RKNE"));
  r.static_trial = dir / "no_rkne.trc";
  ExpectRefused(r, "RKNE");
  // A named marker set the trial does not match.
  r = StaticRequest(session, dir / "o8", false);
  r.marker_set = "gait2354";
  ExpectRefused(r, "gait2354");
}

// The scan route through the stage: a simulated scan of a 1.66 m subject (long thigh, short shank),
// fitted from the generated model; the written model is the subject's within 1% in thigh and shank
// and the track stage reads it; the picture and the fit's summary are written; a scan in millimetres
// is refused naming the option, with nothing written; --scan with --static is refused.
TEST(FitModel, TheScanRouteWritesTheScannedSubjectsModelAndItsPicture) {
  AnthropometricMeasures m;
  m.height = 1.66;
  m.mass = 58.0;
  m.thigh_length = 0.43;
  m.shank_length = 0.39;
  const LegModel subject = GenerateLegModel(m);
  LegPose standing = subject.StandingPose();
  standing.world_from_pelvis.rotation = ExpSO3(Eigen::Vector3d(0.0, 0.0, 0.5));
  ScanOptions scan_options;
  scan_options.num_points = 12000;
  const std::vector<ScanPoint> points = SimulateSurfaceScan(subject, standing.world_from_pelvis, scan_options, 5);
  const fs::path dir = test::TempDir("scan_route");
  WriteScanPly(dir / "scan.ply", points);
  FitRequest r;
  r.scan = dir / "scan.ply";
  r.out = dir / "fit";
  r.scan_fit.coarse_points = 2000;
  const FitSummary s = RunFit(r);
  EXPECT_EQ(s.route, ModelRoute::kScan);
  const SegmentLengths truth = SegmentLengthsOf(subject);
  for (const auto& [fitted, expected, name] :
       {std::tuple{s.lengths.thigh_r, truth.thigh_r, "thigh_r"}, std::tuple{s.lengths.thigh_l, truth.thigh_l, "thigh_l"},
        std::tuple{s.lengths.shank_r, truth.shank_r, "shank_r"}, std::tuple{s.lengths.shank_l, truth.shank_l, "shank_l"}}) {
    EXPECT_NEAR(fitted / expected, 1.0, 0.01) << name << ": " << fitted << " against " << expected;
  }
  EXPECT_TRUE(fs::exists(r.out / "scan_fit.png"));
  EXPECT_FALSE(fs::exists(r.out / "pose.yaml"));  // no session
  const std::string yaml = test::ReadBytes(r.out / "fit.yaml");
  for (const char* key : {"route: scan", "scan:", "residual_m:", "picture: scan_fit.png"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key;
  }
  const LegModel written = ReadSubjectModelWithMesh(r.out / "subject.yaml");  // what legtrack-track --model reads
  EXPECT_NEAR(SegmentLengthsOf(written).thigh_r, s.lengths.thigh_r, 1e-9);

  // A scan in millimetres: refused before anything is written, naming the option that converts it.
  std::vector<ScanPoint> mm = points;
  for (ScanPoint& p : mm) p.position *= 1000.0;
  WriteScanPly(dir / "scan_mm.ply", mm);
  FitRequest bad = r;
  bad.scan = dir / "scan_mm.ply";
  bad.out = dir / "fit_mm";
  test::ExpectRefusedLeavingNothing([&] { RunFit(bad); }, bad.out, "scan_units");
  bad = r;
  bad.out = dir / "fit_both";
  bad.static_trial = dir / "static.trc";
  test::ExpectRefusedLeavingNothing([&] { RunFit(bad); }, bad.out, "not both --scan and --static");
}

TEST(FitTool, TheStaticAndHeightRoutesWriteTheModelAndBadRoutesExitTwoWritingNothing) {
  const fs::path session = SimulateSmall("static_tool", DisturbancePreset::kClean, 1, /*markers=*/true);
  const fs::path dir = test::TempDir("static_run");
  const std::string trial = (session / "markers" / "static.trc").string();
  ASSERT_EQ(test::RunTool("legtrack-fit", "--static " + trial + " --mass 72 --quiet --out " + (dir / "fit").string(),
                          dir / "stderr.txt"),
            0)
      << test::ReadBytes(dir / "stderr.txt");
  EXPECT_TRUE(fs::exists(dir / "fit" / "subject.yaml"));
  EXPECT_TRUE(fs::exists(dir / "fit" / "subject.ply"));
  EXPECT_FALSE(fs::exists(dir / "fit" / "pose.yaml"));
  const std::string yaml = test::ReadBytes(dir / "fit" / "fit.yaml");
  EXPECT_NE(yaml.find("mass_source: --mass"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("route: static"), std::string::npos);
  // The generated model for a height, and its first pose in the session.
  const std::string with_session = "--session " + session.string() + " --rig " + (session / "rig.yaml").string();
  ASSERT_EQ(test::RunTool("legtrack-fit", with_session + " --height 1.75 --mass 70 --quiet --out " + (dir / "generic").string(),
                          dir / "stderr_generic.txt"),
            0)
      << test::ReadBytes(dir / "stderr_generic.txt");
  EXPECT_NE(test::ReadBytes(dir / "generic" / "fit.yaml").find("route: generic"), std::string::npos);
  EXPECT_NEAR(SegmentLengthsOf(ReadLegModel(dir / "generic" / "subject.yaml")).thigh_r, 0.245 * 1.75, 1e-9);
  EXPECT_TRUE(fs::exists(dir / "generic" / "pose.yaml"));
  const std::string model = " --model " + (session / "truth" / "subject.yaml").string();
  const struct {
    std::string args, expected;
  } bad[] = {
      {"--static " + trial + model, "drop --model"},
      {"--session " + session.string() + " --rig " + (session / "rig.yaml").string(), "no subject model"},
      {"--session " + session.string() + " --rig " + (session / "rig.yaml").string() + " --height 0.3", "FitRequest.height = 0.3"},
      {"--static " + trial + " --mass 700", "FitRequest.mass = 700"},
  };
  for (size_t i = 0; i < std::size(bad); ++i) {
    const fs::path out = dir / ("bad" + std::to_string(i));
    const fs::path err = dir / ("e" + std::to_string(i) + ".txt");
    EXPECT_EQ(test::RunTool("legtrack-fit", bad[i].args + " --quiet --out " + out.string(), err), 2) << bad[i].args;
    EXPECT_NE(test::ReadBytes(err).find(bad[i].expected), std::string::npos) << test::ReadBytes(err);
    EXPECT_FALSE(fs::exists(out));
  }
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
