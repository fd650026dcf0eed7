// The person detector of the first pose's floor search (track/person_detector.h): on a clean
// simulated frame the test makes itself it finds the subject where the truth projects, on images
// without a person it finds nobody; the box overlap and the options' checks.
#include "track/person_detector.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "core/image_file.h"
#include "core/rig_io.h"
#include "model/motion_io.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"
#include "tests/test_util.h"
#include "tests/track/simulated_sessions.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;

// One frame of the small preset at 640x480 with `disturbance`.
fs::path SimulateFrame(const std::string& name, DisturbancePreset disturbance) {
  const fs::path session = test::TempDir(name) / "session";
  ScenarioOptions s = ScenarioForPreset(ScenarioPreset::kSmall);
  s.num_frames = 1;
  s.disturbances = ScenarioOptions::DefaultDisturbances(disturbance);
  s.ring.image_width = 640;
  s.ring.image_height = 480;
  test::KeepImagesAndTruthOnly(&s);
  test::SimulateQuietly(s, session);
  return session;
}

// The cameras of `session` whose best box holds the subject: its pelvis and feet (the floor under the
// pelvis) inside the box, the box about as high as the person (the window holds the person in 96 of
// its 128 rows).
int CamerasFindingTheSubject(const fs::path& session, const PersonDetectorOptions& options = {}) {
  const Rig rig = ReadRig(session / "rig.yaml");
  const LegPose truth = ReadMotionCsv(session / "truth" / "angles.csv").poses[0];
  const Eigen::Vector3d pelvis = truth.world_from_pelvis.translation;
  int found = 0;
  for (const Camera& camera : rig.cameras) {
    const ImageU8 image = ReadImageU8(session / camera.name / "000000.png", ColorMode::kBgr);
    const std::vector<PersonBox> people = DetectPeople(image, options);
    if (people.empty()) continue;
    const PersonBox& best = people.front();
    Eigen::Vector2d p, floor, head;
    if (!camera.Project(pelvis, &p) || !camera.Project(Eigen::Vector3d(pelvis.x(), pelvis.y(), 0.0), &floor) ||
        !camera.Project(Eigen::Vector3d(pelvis.x(), pelvis.y(), 1.75), &head)) {
      continue;
    }
    const double person = std::abs(floor.y() - head.y()), box = best.y1 - best.y0;
    found += best.score > options.min_score && p.x() > best.x0 && p.x() < best.x1 && p.y() > best.y0 &&
             p.y() < best.y1 && box > 0.9 * person && box < 1.8 * person;
  }
  return found;
}

TEST(PersonDetector, FindsTheSimulatedSubjectWhereTheTruthProjectsAndNobodyInAnEmptyImage) {
  const fs::path session = SimulateFrame("detector", DisturbancePreset::kClean);
  EXPECT_EQ(CamerasFindingTheSubject(session), 4);
  // No person: a flat gray image and one of noise.
  ImageU8 flat(640, 480, 3);
  for (std::size_t i = 0; i < flat.data.size(); ++i) flat.data[i] = 128;
  EXPECT_TRUE(DetectPeople(flat).empty());
  std::mt19937 random(3);
  ImageU8 noise(640, 480, 3);
  for (std::uint8_t& v : noise.data) v = static_cast<std::uint8_t>(random() & 0xff);
  EXPECT_TRUE(DetectPeople(noise).empty());
  PersonDetectorOptions off;
  off.enabled = false;
  EXPECT_TRUE(DetectPeople(ReadImageU8(session / "cam1" / "000000.png", ColorMode::kBgr), off).empty());
}

// 25% of the pixels replaced by noise (the paper's noisy sessions): the median filter run before the
// detector lets it find the subject again (without it the noise breaks the gradients of its
// histograms).
TEST(PersonDetector, FindsTheSubjectInImpulseNoiseThroughTheMedianFilter) {
  const fs::path session = SimulateFrame("detector_noise", DisturbancePreset::kNoise25);
  PersonDetectorOptions unfiltered;
  unfiltered.median_aperture = 0;
  const int with = CamerasFindingTheSubject(session), without = CamerasFindingTheSubject(session, unfiltered);
  std::cout << "cameras finding the subject in 25% noise: " << with << " with the median filter, " << without
            << " without\n";
  EXPECT_GE(with, 3);
  EXPECT_GT(with, without);
}

TEST(PersonDetector, BoxOverlapAndOptions) {
  const PersonBox a{0, 0, 10, 10, 1.0}, b{5, 0, 15, 10, 1.0}, c{20, 20, 30, 30, 1.0};
  EXPECT_DOUBLE_EQ(BoxIoU(a, a), 1.0);
  EXPECT_DOUBLE_EQ(BoxIoU(a, b), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(BoxIoU(a, c), 0.0);
  PersonDetectorOptions o;
  o.rows = 100;
  EXPECT_THAT(test::ErrorOf([&] { o.Validate(); }), ::testing::HasSubstr("PersonDetectorOptions.rows = 100"));
  o = {};
  o.min_score = -1;
  EXPECT_THAT(test::ErrorOf([&] { o.Validate(); }), ::testing::HasSubstr("min_score"));
  o = {};
  o.median_aperture = 4;
  EXPECT_THAT(test::ErrorOf([&] { o.Validate(); }), ::testing::HasSubstr("PersonDetectorOptions.median_aperture = 4"));
}

}  // namespace
}  // namespace legtrack
