// Gap-edge outlier rejection (capture/marker_outliers.h): synthetic trajectories with known bad
// samples, and the stale samples next to gaps in the AddBiomechanics walking trials.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "capture/marker_outliers.h"
#include "capture/recording_io.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

// One marker on a fast trajectory: 1.5 m/s forward plus a 2 Hz, 10 cm swing (peak acceleration
// 16 m/s^2), at 100 Hz.
MarkerRecording Swing(int num_frames) {
  MarkerRecording rec({"M"}, 100, num_frames, "swing.trc");
  for (int f = 0; f < num_frames; ++f) {
    const double t = f / 100.0;
    rec.SetTime(f, t);
    rec.SetPosition(f, 0, Eigen::Vector3d(1.5 * t + 0.1 * std::sin(2 * M_PI * 2 * t), 0.0, 0.5 + 0.1 * std::cos(2 * M_PI * 2 * t)));
  }
  return rec;
}

TEST(GapOutliers, RejectsStaleSamplesOnBothEdgesOfAGapAndNothingElse) {
  MarkerRecording rec = Swing(100);
  for (int f = 30; f < 34; ++f) rec.SetMissing(f, 0);
  for (int f = 60; f < 62; ++f) rec.SetMissing(f, 0);
  rec.SetPosition(34, 0, rec.Position(29, 0));  // after the gap: the value from before it (sample-and-hold)
  rec.SetPosition(59, 0, rec.Position(59, 0) + Eigen::Vector3d(0.06, 0, 0));  // before a gap: 6 cm off
  const GapOutlierResult out = RejectGapOutliers(rec, {});
  ASSERT_EQ(out.rejected.size(), 2u);
  EXPECT_EQ(out.rejected[0].frame, 34);
  EXPECT_EQ(out.rejected[1].frame, 59);
  EXPECT_NEAR(out.rejected[1].deviation, 0.06, 0.005);
  EXPECT_FALSE(out.cleaned.IsValid(34, 0));
  EXPECT_FALSE(out.cleaned.IsValid(59, 0));
  EXPECT_TRUE(out.cleaned.IsValid(35, 0));
  EXPECT_TRUE(out.cleaned.IsValid(58, 0));
  EXPECT_EQ(out.num_tested, 4 + 1 + 1);  // 29, 34, 59, 62, then 35 and 58 once their neighbours went
}

TEST(GapOutliers, KeepsGoodSamplesNextToGapsEvenAtHighAcceleration) {
  MarkerRecording rec = Swing(100);
  for (int f : {10, 11, 12, 40, 41, 43, 44, 70}) rec.SetMissing(f, 0);  // 42: one sample between two gaps
  const GapOutlierResult out = RejectGapOutliers(rec, {});
  EXPECT_TRUE(out.rejected.empty()) << out.rejected.front().frame;
  EXPECT_GT(out.num_tested, 5);
}

TEST(GapOutliers, RejectsIsolatedSamplesThatCannotBeChecked) {
  MarkerRecording rec = Swing(60);
  for (int f = 0; f < 60; ++f) {
    if (f != 30 && f != 31) rec.SetMissing(f, 0);  // two samples, no support within 10 frames
  }
  const GapOutlierResult out = RejectGapOutliers(rec, {});
  ASSERT_EQ(out.rejected.size(), 2u);
  EXPECT_TRUE(std::isnan(out.rejected[0].deviation));
  GapOutlierOptions off;
  off.enabled = false;
  EXPECT_TRUE(RejectGapOutliers(rec, off).rejected.empty());
}

TEST(GapOutliers, OptionsAreValidated) {
  GapOutlierOptions o;
  o.threshold = 0;
  EXPECT_NE(test::ErrorOf([&] { o.Validate(); }).find("ik.gap_outliers.threshold"), std::string::npos);
  o = {};
  o.window_frames = 2;
  EXPECT_NE(test::ErrorOf([&] { o.Validate(); }).find("ik.gap_outliers.window_frames"), std::string::npos);
}

// The walking trials' gap edges: the known stale samples are rejected; a rejected sample is either
// more than 3 cm off its trajectory or could not be checked (r_thigh5, present in ~10% of frames,
// in runs of 1-2 samples). DJ1's r_toe gap edges (consistent within 6 mm) are kept.
TEST(GapOutliers, AddBiomechanicsWalkingGapEdges) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "addbio_opencap_subject4/MarkerData";
  for (const char* trial : {"walking1", "walking2", "walking4", "walkingTS1", "walkingTI1", "walkingTO1"}) {
    const MarkerRecording rec = ReadMarkerRecording(dir / (std::string(trial) + ".trc"));
    const GapOutlierResult out = RejectGapOutliers(rec, {});
    std::printf("%s: %d gap-edge samples tested, %zu rejected:", trial, out.num_tested, out.rejected.size());
    for (const RejectedSample& r : out.rejected) {
      std::printf(" %s@%d(%.1f mm)", rec.marker_names()[r.marker].c_str(), r.frame, 1000 * r.deviation);
      if (std::isnan(r.deviation)) {
        EXPECT_EQ(rec.marker_names()[r.marker], "r_thigh5") << trial;
      }
    }
    std::printf("\n");
    EXPECT_GE(out.rejected.size(), 1u);
  }
  const MarkerRecording to1 = ReadMarkerRecording(dir / "walkingTO1.trc");
  const GapOutlierResult out = RejectGapOutliers(to1, {});
  auto rejected = [&](const std::string& marker, int frame) {
    for (const RejectedSample& r : out.rejected) {
      if (to1.marker_names()[r.marker] == marker && r.frame == frame) return true;
    }
    return false;
  };
  EXPECT_TRUE(rejected("L_thigh2", 22));  // 11 cm off after its gap (frames 18-21)
  EXPECT_TRUE(rejected("L_thigh4", 18));  // 13 cm jump into its gap
  EXPECT_TRUE(rejected("r_thigh3", 9));   // the pre-gap position repeated after the gap
  const MarkerRecording dj1 = ReadMarkerRecording(dir / "DJ1.trc");
  const GapOutlierResult dj = RejectGapOutliers(dj1, {});
  for (const RejectedSample& r : dj.rejected) {
    std::printf("DJ1: %s@%d (%.1f mm) rejected\n", dj1.marker_names()[r.marker].c_str(), r.frame, 1000 * r.deviation);
    EXPECT_NE(dj1.marker_names()[r.marker], "r_toe");
  }
}

}  // namespace
}  // namespace legtrack
