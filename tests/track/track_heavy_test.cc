// The paper's hardest experiment on a short clip (figure 5): 4 cameras at 640x480, 25% of the pixels
// replaced by noise, three enduring gray bars, and the person invisible to the first camera in the
// last quarter. With the prior the figures hold (hip flexion, knee, ankle RMSE <= 3 degrees,
// the mean over the 12 joints <= 4, no loss of track, the first camera left out once the person is
// gone from it); without the prior, on the same session, the errors are clearly larger. The long
// (300-frame) runs of every scenario are bench/track_validation.sh's.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/csv.h"
#include "model/motion_io.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "tests/track/simulated_sessions.h"
#include "tests/track/walking_prior.h"
#include "track/track_stage.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;
constexpr int kFrames = 48;

JointAngles RmsErrorDegrees(const Motion& tracked, const Motion& truth) {
  JointAngles sum = JointAngles::Zero();
  for (size_t i = 0; i < tracked.NumFrames(); ++i) sum += (tracked.poses[i].angles - truth.poses[i].angles).cwiseAbs2();
  return (sum / tracked.NumFrames()).cwiseSqrt() / kDeg;
}

TEST(TrackHeavy, BarsNoiseAndADroppedCameraAreTrackedWithThePriorAndNotWithout) {
  const fs::path root = test::TempDir("fig5");
  ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kBars3);
  s.num_frames = kFrames;
  // The dropout preset's: the rig's first camera, the last quarter.
  s.disturbances.dropout = ScenarioOptions::DefaultDisturbances(DisturbancePreset::kDropout).dropout;
  test::KeepImagesAndTruthOnly(&s);
  const fs::path session = root / "session";
  test::SimulateQuietly(s, session);


  TrackRequest r;
  r.session = session;
  r.rig = session / "rig.yaml";
  r.model = session / "truth" / "subject.yaml";
  r.prior = test::WriteWalkingPrior(root);
  r.init = session / "truth" / "angles.csv";
  r.overlay_every = 0;
  r.overlay_video = false;
  r.progress.mode = ProgressOptions::Mode::kNever;
  r.out = root / "with_prior";
  const TrackSummary with = RunTrack(r);
  r.out = root / "without_prior";
  r.tracker.use_prior = false;
  RunTrack(r);

  const Motion truth = ReadMotionCsv(session / "truth" / "angles.csv");
  const JointAngles e = RmsErrorDegrees(ReadMotionCsv(root / "with_prior" / "angles.csv"), truth);
  const JointAngles f = RmsErrorDegrees(ReadMotionCsv(root / "without_prior" / "angles.csv"), truth);
  for (int j : {kHipFlexionR, kKneeAngleR, kAnkleAngleR, kHipFlexionL, kKneeAngleL, kAnkleAngleL}) {
    EXPECT_LE(e(j), 3.0) << kJointNames[j];
  }
  EXPECT_LE(e.mean(), 4.0);
  EXPECT_EQ(with.lost_frames, 0) << with.BriefReport();
  EXPECT_GT(f.mean(), e.mean() + 1.0) << "without the prior " << f.mean() << " deg, with it " << e.mean();
  // The first camera is left out once the person is gone from it (the last quarter), and not before.
  const CsvTable d = ReadNumericCsv(root / "with_prior" / "diagnostics.csv");
  const std::vector<double> used = d.Column("cam1_used");
  ASSERT_EQ(used.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(used[i], i < 3 * kFrames / 4 ? 1.0 : 0.0) << "frame " << i;
  }
}

}  // namespace
}  // namespace legtrack
