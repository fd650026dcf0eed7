// The track stage on a small simulated session (the `small` preset: 4 cameras at 320x240, a coarse
// subject): accuracy against the session's truth, the outputs, resuming an interrupted run, and every
// bad input refused before anything is written.
#include "track/track_stage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/image_file.h"
#include "core/rig_io.h"
#include "model/model_io.h"
#include "model/motion_io.h"
#include "prior/prior_file.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "tests/track/simulated_sessions.h"
#include "track/tracker.h"
#include "tests/track/walking_prior.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;
constexpr int kFrames = 8;

// The session and the prior, made once per test case (ctest runs every case in its own process, in
// parallel, so each makes its own in its own folder).
struct SmallLab {
  fs::path session;
  fs::path prior;
};

const SmallLab& Lab() {
  static const SmallLab lab = [] {
    const fs::path root = test::TempDir("lab");
    SmallLab l;
    l.session = root / "session";
    ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kSmall);
    s.num_frames = kFrames;
    test::KeepImagesAndTruthOnly(&s);
    test::SimulateQuietly(s, l.session);
    l.prior = test::WriteWalkingPrior(root);
    return l;
  }();
  return lab;
}

TrackRequest Request(const fs::path& out) {
  const SmallLab& lab = Lab();
  TrackRequest r;
  r.session = lab.session;
  r.rig = lab.session / "rig.yaml";
  r.model = lab.session / "truth" / "subject.yaml";
  r.prior = lab.prior;
  r.init = lab.session / "truth" / "angles.csv";
  r.out = out;
  r.overlay_every = 4;
  r.progress.mode = ProgressOptions::Mode::kNever;
  r.tracker.num_threads = 2;
  return r;
}

// Per-joint RMSE (degrees) and the pelvis position RMSE (m) of a tracked motion against the truth.
void Errors(const Motion& tracked, const Motion& truth, JointAngles* rmse, double* pelvis) {
  *rmse = JointAngles::Zero();
  *pelvis = 0.0;
  ASSERT_EQ(tracked.NumFrames(), truth.NumFrames());
  for (size_t i = 0; i < tracked.NumFrames(); ++i) {
    *rmse += (tracked.poses[i].angles - truth.poses[i].angles).cwiseAbs2();
    *pelvis += (tracked.poses[i].world_from_pelvis.translation - truth.poses[i].world_from_pelvis.translation).squaredNorm();
  }
  *rmse = (*rmse / tracked.NumFrames()).cwiseSqrt() / kDeg;
  *pelvis = std::sqrt(*pelvis / tracked.NumFrames());
}

TEST(TrackStage, TracksACleanSessionWithinTheCleanFiguresAndWritesEveryOutput) {
  const fs::path out = test::OutputPath("clean");
  const TrackSummary s = RunTrack(Request(out));
  EXPECT_EQ(s.frames, kFrames);
  EXPECT_EQ(s.lost_frames, 0) << s.BriefReport();
  const Motion tracked = ReadMotionCsv(out / "angles.csv");
  const Motion truth = ReadMotionCsv(Lab().session / "truth" / "angles.csv");
  JointAngles rmse;
  double pelvis = 0.0;
  Errors(tracked, truth, &rmse, &pelvis);
  // The clean figures (hip flexion, knee, ankle 2 degrees; hip adduction 3; hip rotation and
  // subtalar 5; pelvis 1 cm), here at 320x240 on a coarse subject.
  for (int side = 0; side < 2; ++side) {
    const int o = 6 * side;
    EXPECT_LT(rmse(o + kHipFlexionR), 2.0) << "side " << side;
    EXPECT_LT(rmse(o + kKneeAngleR), 2.0) << "side " << side;
    EXPECT_LT(rmse(o + kAnkleAngleR), 2.0) << "side " << side;
    EXPECT_LT(rmse(o + kHipAdductionR), 3.0) << "side " << side;
    EXPECT_LT(rmse(o + kHipRotationR), 5.0) << "side " << side;
    EXPECT_LT(rmse(o + kSubtalarAngleR), 5.0) << "side " << side;
  }
  EXPECT_LT(pelvis, 0.01);
  for (const char* f : {"angles.mot", "diagnostics.csv", "warnings.txt", "track.yaml", "overlays/cam1/000000.png",
                        "overlays/cam1/000004.png", "overlays/cam4.mp4"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  EXPECT_FALSE(fs::exists(out / "journal.csv"));
  const CsvTable diagnostics = ReadNumericCsv(out / "diagnostics.csv");
  ASSERT_EQ(diagnostics.NumRows(), static_cast<size_t>(kFrames));
  for (const char* column : {"cam1_matched", "cam1_outliers", "prior_weight", "prior_pull", "confidence"}) {
    EXPECT_GE(diagnostics.ColumnIndex(column), 0) << column;
  }
  for (double m : diagnostics.Column("correspondences")) EXPECT_GT(m, 200);
  // The leg-swap check tells the tracked pose from its mirror: the image supports the tracked pose's
  // edges far better than those of the pose with the legs exchanged, and no frame is flagged.
  const std::vector<double> support = diagnostics.Column("edge_support");
  const std::vector<double> swapped = diagnostics.Column("swap_edge_support");
  for (size_t i = 0; i < support.size(); ++i) {
    EXPECT_GT(support[i], swapped[i] + 0.3) << "frame " << i << ": " << support[i] << " vs " << swapped[i];
  }
  EXPECT_EQ(s.swap_frames, 0);
  EXPECT_NE(test::ReadBytes(out / "track.yaml").find("program: legtrack"), std::string::npos);
}

TEST(TrackStage, AStoppedRunResumesToTheSameResultAsAnUninterruptedOne) {
  const fs::path whole = test::OutputPath("whole"), parts = test::OutputPath("parts");
  TrackRequest r = Request(whole);
  r.overlay_video = false;
  RunTrack(r);
  r.out = parts;
  r.stop_after = 3;
  const TrackSummary first = RunTrack(r);
  EXPECT_TRUE(first.stopped);
  EXPECT_FALSE(fs::exists(parts)) << "a stopped run commits nothing";
  EXPECT_TRUE(fs::exists(fs::path(parts.string() + ".partial") / "journal.csv"));
  r.stop_after = 0;
  r.resume = true;
  const TrackSummary second = RunTrack(r);
  EXPECT_EQ(second.resumed_frames, 3);
  EXPECT_EQ(second.frames, kFrames);
  const Motion a = ReadMotionCsv(whole / "angles.csv"), b = ReadMotionCsv(parts / "angles.csv");
  ASSERT_EQ(a.NumFrames(), b.NumFrames());
  for (size_t i = 0; i < a.NumFrames(); ++i) {
    EXPECT_LT((a.poses[i].angles - b.poses[i].angles).cwiseAbs().maxCoeff(), 1e-6) << "frame " << i;
  }
  EXPECT_FALSE(fs::exists(fs::path(parts.string() + ".partial")));
}

TEST(TrackStage, AFrameMissingInOneCameraLeavesThatCameraOutOfThatFrameWithAWarning) {
  const fs::path session = test::TempDir("session") / "session";
  fs::copy(Lab().session, session, fs::copy_options::recursive);
  fs::remove(session / "cam2" / "000003.png");
  TrackRequest r = Request(test::OutputPath("missing"));
  r.session = session;
  r.rig = session / "rig.yaml";
  const TrackSummary s = RunTrack(r);
  EXPECT_EQ(s.frames, kFrames);
  const std::string warnings = test::ReadBytes(r.out / "warnings.txt");
  EXPECT_NE(warnings.find("frame 3: cam2 left out (no image this frame)"), std::string::npos) << warnings;
  const CsvTable d = ReadNumericCsv(r.out / "diagnostics.csv");
  EXPECT_EQ(d.Column("cam2_used")[3], 0.0);
  EXPECT_EQ(d.Column("cam2_used")[2], 1.0);
  EXPECT_EQ(d.Column("cameras_used")[3], 3.0);
}

TEST(TrackStage, TheFirstPoseComesFromTheMotRowAtTheFirstTrackedFramesTime) {
  TrackRequest r = Request(test::OutputPath("from_mot"));
  r.init = Lab().session / "truth" / "angles.mot";
  r.frames = "2:4";
  r.overlay_every = 0;
  r.overlay_video = false;
  const TrackSummary s = RunTrack(r);
  EXPECT_EQ(s.frames, 3);
  const std::string yaml = test::ReadBytes(r.out / "track.yaml");
  EXPECT_NE(yaml.find("angles.mot row 2 (time 0.0333"), std::string::npos) << yaml;
  const Motion tracked = ReadMotionCsv(r.out / "angles.csv");
  EXPECT_EQ(tracked.first_frame, 2);
  const Motion truth = ReadMotionCsv(Lab().session / "truth" / "angles.csv");
  EXPECT_LT((tracked.poses[0].angles - truth.poses[2].angles).cwiseAbs().maxCoeff(), 3 * kDeg);
}

// Started with the legs exchanged (the right leg's angles on the left; at frame 0 the hips are 39 deg
// apart in flexion), the tracker flags the first frame as swapped, tracks it again from the legs
// exchanged back and keeps that; the run then meets the clean figures. With correct_swap off the
// swap is flagged and left.
TEST(TrackStage, LegsSwappedAtTheStartAreFlaggedAndExchangedBack) {
  const fs::path dir = test::TempDir("swap");
  const Motion truth = ReadMotionCsv(Lab().session / "truth" / "angles.csv");
  PoseFile start;
  start.pose = SwapLegs(truth.poses[0]);
  start.frame = 0;
  WritePoseYaml(dir / "swapped.yaml", start);
  TrackRequest r = Request(dir / "corrected");
  r.init = dir / "swapped.yaml";
  r.overlay_every = 0;
  r.overlay_video = false;
  const TrackSummary s = RunTrack(r);
  EXPECT_GE(s.swap_corrections, 1) << s.BriefReport();
  const CsvTable d = ReadNumericCsv(r.out / "diagnostics.csv");
  EXPECT_EQ(d.Column("swap_corrected")[0], 1.0);
  const std::vector<double> corrected = d.Column("swap_corrected");
  for (size_t i = 1; i < corrected.size(); ++i) EXPECT_EQ(corrected[i], 0.0) << "frame " << i;
  EXPECT_NE(test::ReadBytes(r.out / "warnings.txt").find("frame 0: the legs had swapped and were exchanged back"),
            std::string::npos);
  JointAngles rmse;
  double pelvis = 0.0;
  Errors(ReadMotionCsv(r.out / "angles.csv"), truth, &rmse, &pelvis);
  for (int side = 0; side < 2; ++side) {
    EXPECT_LT(rmse(6 * side + kHipFlexionR), 2.0) << "side " << side;
    EXPECT_LT(rmse(6 * side + kKneeAngleR), 2.0) << "side " << side;
  }

  r.out = dir / "flagged";
  r.tracker.correct_swap = false;
  const TrackSummary flagged = RunTrack(r);
  EXPECT_EQ(flagged.swap_corrections, 0);
  EXPECT_GE(flagged.swap_frames, 1) << flagged.BriefReport();
  EXPECT_EQ(ReadNumericCsv(r.out / "diagnostics.csv").Column("swap_suspected")[0], 1.0);
}

// Runs `request` expecting an InputError containing `expected`, and nothing written at its output.
void ExpectRefused(const TrackRequest& request, const std::string& expected) {
  test::ExpectRefusedLeavingNothing([&] { RunTrack(request); }, request.out, expected);
}

TEST(TrackStage, BadInputIsRefusedBeforeAnyFrameAndNothingIsWritten) {
  const fs::path dir = test::TempDir("bad");
  // A rig without the session's cam3.
  Rig rig = ReadRig(Lab().session / "rig.yaml");
  rig.cameras.erase(rig.cameras.begin() + 2);
  rig.summary.clear();
  WriteRig(dir / "rig_without_cam3.yaml", rig);
  TrackRequest r = Request(dir / "out1");
  r.rig = dir / "rig_without_cam3.yaml";
  ExpectRefused(r, "cam3");

  // A camera's images of another size than the rig's.
  const fs::path session = dir / "session";
  fs::copy(Lab().session, session, fs::copy_options::recursive);
  WritePng(session / "cam1" / "000000.png", ImageU8(300, 200, 3));
  r = Request(dir / "out2");
  r.session = session;
  ExpectRefused(r, "000000.png");

  // A prior over a joint the model does not have.
  const fs::path prior = dir / "bad_prior.yaml";
  for (const fs::path& from : {Lab().prior, DefaultSamplesPath(Lab().prior)}) {
    std::string text = test::ReadBytes(from);
    for (size_t at; (at = text.find("subtalar_angle_l")) != std::string::npos;) text.replace(at, 16, "lumbar_extension");
    WriteFileAtomically(from == Lab().prior ? prior : DefaultSamplesPath(prior), text);
  }
  r = Request(dir / "out3");
  r.prior = prior;
  ExpectRefused(r, "lumbar_extension");

  // A subject model without a surface (its mesh file holds vertices and no triangles).
  LegModelDefinition definition = ReadLegModel(Lab().session / "truth" / "subject.yaml").definition();
  definition.mesh.triangles.clear();
  WriteLegModel(dir / "no_mesh.yaml", LegModel::FromDefinition(definition));
  r = Request(dir / "out4");
  r.model = dir / "no_mesh.yaml";
  ExpectRefused(r, "no surface mesh");

  // A first pose outside the joint limits.
  PoseFile pose;
  pose.pose = ReadMotionCsv(Lab().session / "truth" / "angles.csv").poses[0];
  pose.pose.angles(kKneeAngleL) = -40 * kDeg;
  WritePoseYaml(dir / "bad_pose.yaml", pose);
  r = Request(dir / "out5");
  r.init = dir / "bad_pose.yaml";
  ExpectRefused(r, "knee_angle_l = -40 degrees is outside the model's limits");

  // A session with no frames.
  const fs::path empty = dir / "empty";
  fs::create_directories(empty);
  fs::copy_file(Lab().session / "session.yaml", empty / "session.yaml");
  for (const char* c : {"cam1", "cam2", "cam3", "cam4"}) fs::create_directories(empty / c);
  r = Request(dir / "out6");
  r.session = empty;
  ExpectRefused(r, "no frames");

  // No prior given while the prior is on.
  r = Request(dir / "out7");
  r.prior.clear();
  ExpectRefused(r, "--no-prior");
}

}  // namespace
}  // namespace legtrack
