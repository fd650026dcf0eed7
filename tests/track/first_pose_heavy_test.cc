// The first pose found with no help on the paper's disturbed sessions at their full size (4 cameras at
// 640x480, one frame each): 25% noise with 50 moving boxes (figure 4), three enduring bars (figure 5),
// and the jumping jack's wide start with the standing posture. Each was missed before the chosen
// candidate was polished, the detector ran on median-filtered images and the standing posture tried
// wider stances (docs/VALIDATION.md, "First pose"). About 10 s each in Release: heavy, so the
// sanitizer run leaves them out.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>

#include "model/motion_io.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "tests/track/simulated_sessions.h"
#include "track/fit_stage.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

fs::path SimulateFirstFrame(ScenarioPreset preset) {
  const fs::path session = test::TempDir(ScenarioPresetToString(preset)) / "session";
  ScenarioOptions s = ScenarioForPreset(preset);
  s.num_frames = 1;
  test::KeepImagesAndTruthOnly(&s);
  test::SimulateQuietly(s, session);
  return session;
}

// Within the 2 cm and 5 degrees of the truth: the pelvis position and orientation, hip
// flexion, hip adduction (the jumping jack's spread) and the knees.
void ExpectFoundNearTheTruth(ScenarioPreset preset, Posture posture) {
  const fs::path session = SimulateFirstFrame(preset);
  FitRequest r;
  r.session = session;
  r.rig = session / "rig.yaml";
  r.model = session / "truth" / "subject.yaml";
  r.out = test::OutputPath(std::string("fit_") + ScenarioPresetToString(preset));
  r.first_pose.posture = posture;
  r.first_pose.num_threads = 2;
  r.first_pose.tracker.num_threads = 2;
  const FitSummary s = RunFit(r);
  const LegPose truth = ReadMotionCsv(session / "truth" / "angles.csv").poses[0];
  const LegPose& found = s.first_pose.pose;
  const double pelvis = (found.world_from_pelvis.translation - truth.world_from_pelvis.translation).norm();
  const double rotation = LogSO3(found.world_from_pelvis.rotation * truth.world_from_pelvis.rotation.transpose()).norm() / kDeg;
  const JointAngles joints = (found.angles - truth.angles).cwiseAbs() / kDeg;
  std::cout << ScenarioPresetToString(preset) << ": " << s.BriefReport() << "\n  against the truth: pelvis "
            << pelvis * 100 << " cm, rotation " << rotation << " deg, joints (deg) " << joints.transpose() << "\n";
  EXPECT_LT(pelvis, 0.02);
  EXPECT_LT(rotation, 5.0);
  for (int j : {kHipFlexionR, kHipFlexionL, kHipAdductionR, kHipAdductionL, kKneeAngleR, kKneeAngleL}) {
    EXPECT_LT(joints(j), 5.0) << kJointNames[j];
  }
}

TEST(FirstPoseHeavy, FoundBehindFiftyMovingBoxesInNoise) {
  ExpectFoundNearTheTruth(ScenarioPreset::kBoxes50, Posture::kWalking);
}

TEST(FirstPoseHeavy, FoundBehindThreeBarsInNoise) { ExpectFoundNearTheTruth(ScenarioPreset::kBars3, Posture::kWalking); }

TEST(FirstPoseHeavy, FoundInAJumpingJacksWideStartWithTheStandingPosture) {
  ExpectFoundNearTheTruth(ScenarioPreset::kJumping, Posture::kStanding);
}

}  // namespace
}  // namespace legtrack
