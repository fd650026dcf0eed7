// legtrack-convert's pictures (capture/convert_charts.h drawn by render/chart.h): both PNGs written
// and decodable for a simulated trial with flagged frames and a reference, what they show (the chart
// specs), and the shading of the flagged frames in the picture itself.
#include <gtest/gtest.h>

#include <cmath>

#include "capture/convert.h"
#include "capture/convert_charts.h"
#include "capture/trc.h"
#include "core/image_file.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/motion.h"
#include "model/motion_io.h"
#include "render/chart.h"
#include "tests/capture/simulated_trials.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::TempDir;

// Simulated walking markers of the generated model, with the pelvis markers missing in frames 20-25
// (flagged by IK).
MarkerRecording WalkWithAGap(const LegModel& model, Motion* motion) {
  *motion = test::NoiseFreeMotion(MotionKind::kWalking, model);
  MarkerRecording rec = test::SimulateMarkers(model, *motion, "walk.trc");
  for (int f = 20; f <= 25; ++f) {
    rec.SetMissing(f, rec.MarkerIndex("RASI"));
    rec.SetMissing(f, rec.MarkerIndex("LASI"));
  }
  return rec;
}

TEST(ConvertPictures, BothPicturesAreWrittenAndShowTheTrial) {
  const auto dir = TempDir("convert_pictures");
  const LegModel model = GenerateLegModel({});
  Motion motion;
  WriteTrc(dir / "walk.trc", WalkWithAGap(model, &motion));
  WriteMotionMot(dir / "truth.mot", motion);
  ConvertOptions options;
  options.out_dir = dir / "out";
  options.write_prior = false;
  options.chart_png = [](const LineChart& chart) { return LineChartPng(chart); };
  const ConvertTrial trial(dir / "walk.trc", {}, dir / "truth.mot");
  const ConvertSummary summary = RunConvert({trial}, options);
  ASSERT_EQ(summary.trials[0].ik.num_flagged, 6);

  // What the pictures show, from the same conversion in memory.
  const ConvertedTrial c = ConvertOneTrial(trial, options);
  const LineChart angles = TrialAnglesChart(c);
  ASSERT_EQ(angles.panels.size(), 6u);
  EXPECT_NE(angles.title.find("walk.trc"), std::string::npos);
  EXPECT_NE(angles.title.find("truth.mot"), std::string::npos);
  const std::vector<std::string> titles = {"hip flexion",  "hip adduction",      "hip rotation",
                                           "knee flexion", "ankle dorsiflexion", "subtalar"};
  const double dt = c.ik.times[1] - c.ik.times[0];
  for (size_t p = 0; p < 6; ++p) {
    const ChartPanel& panel = angles.panels[p];
    EXPECT_EQ(panel.title.rfind(titles[p], 0), 0u) << panel.title;
    ASSERT_EQ(panel.series.size(), 4u);  // right, left, and the reference's two, dashed
    EXPECT_FALSE(panel.series[0].dashed);
    EXPECT_TRUE(panel.series[2].dashed);
    EXPECT_EQ(panel.series[0].colour, panel.series[2].colour);
    EXPECT_FALSE(panel.series[0].colour == panel.series[1].colour);
    ASSERT_EQ(panel.shaded.size(), 1u);  // frames 20-25
    EXPECT_NEAR(panel.shaded[0].x_begin, c.ik.times[20] - 0.5 * dt, 1e-9);
    EXPECT_NEAR(panel.shaded[0].x_end, c.ik.times[25] + 0.5 * dt, 1e-9);
    EXPECT_TRUE(std::isnan(panel.series[0].y[22]));  // flagged: no value
  }
  // Degrees: the knee panel's right series at frame 40 is the IK angle in degrees.
  EXPECT_NEAR(angles.panels[3].series[0].y[40], c.ik.frames[40].pose.angles[kKneeAngleR] * 180 / M_PI, 1e-9);
  EXPECT_NEAR(angles.panels[3].series[2].y[40], motion.poses[40].angles[kKneeAngleR] * 180 / M_PI, 1e-6);
  const LineChart errors = TrialMarkerErrorChart(c);
  ASSERT_EQ(errors.panels.size(), 1u);
  ASSERT_EQ(errors.panels[0].horizontal_lines.size(), 2u);
  EXPECT_EQ(errors.panels[0].horizontal_lines[0].y, 20.0);  // OpenSim: RMS < 2 cm
  EXPECT_EQ(errors.panels[0].horizontal_lines[1].y, 40.0);  // max < 4 cm
  EXPECT_TRUE(errors.panels[0].horizontal_lines[0].dashed);
  EXPECT_NEAR(errors.panels[0].series[1].y[40], 1000 * c.ik.frames[40].max_error, 1e-9);

  // The files: decodable PNGs of the charts' size, exactly the charts drawn.
  const ImageU8 angles_png = ReadStoredImageU8(dir / "out" / "walk_angles.png", 3);
  const ImageU8 errors_png = ReadStoredImageU8(dir / "out" / "walk_marker_errors.png", 3);
  const ChartLayout layout = LayOutChart(angles);
  EXPECT_EQ(angles_png.width, 1200);
  EXPECT_EQ(angles_png.width, layout.width);
  EXPECT_EQ(angles_png.height, layout.height);
  EXPECT_EQ(errors_png.width, 1200);
  EXPECT_EQ(errors_png.height, LayOutChart(errors).height);
  EXPECT_EQ(angles_png, DrawLineChart(angles));
  EXPECT_EQ(errors_png, DrawLineChart(errors));
  // The flagged frames are shaded across the plot area, other times are not.
  const ChartOptions defaults;
  auto shaded_fraction = [&](const ImageU8& image, const ChartPanelLayout& p, double t) {
    const int x = static_cast<int>(std::lround(p.XToPixel(t)));
    int shaded = 0;
    for (int y = p.plot_top + 1; y < p.plot_bottom; ++y) shaded += image.Bgr(x, y) == defaults.shade_colour;
    return static_cast<double>(shaded) / (p.plot_bottom - p.plot_top - 1);
  };
  for (size_t p = 0; p < 6; ++p) {
    EXPECT_GT(shaded_fraction(angles_png, layout.panels[p], c.ik.times[22] + 0.3 * dt), 0.7) << p;
    EXPECT_EQ(shaded_fraction(angles_png, layout.panels[p], c.ik.times[60] + 0.3 * dt), 0.0) << p;
  }
  const ChartPanelLayout errors_panel = LayOutChart(errors).panels[0];
  EXPECT_GT(shaded_fraction(errors_png, errors_panel, c.ik.times[22]), 0.7);
  EXPECT_DOUBLE_EQ(errors_panel.y_min, 0.0);
  EXPECT_GT(errors_panel.y_max, 40.0);  // the max guideline inside the frame, not on it
}

// With a marker excluded from the fit the marker error picture has a second panel, the excluded
// markers' errors: one pelvis marker 2 cm off its place shows there, not in the fit's panel.
TEST(ConvertPictures, ExcludedMarkersHaveTheirOwnPanel) {
  const auto dir = TempDir("convert_pictures_excluded");
  const LegModel model = GenerateLegModel({});
  MarkerRecording rec = test::SimulateMarkers(model, test::NoiseFreeMotion(MotionKind::kWalking, model), "walk.trc");
  test::ShiftMarker(&rec, "LPSI", Eigen::Vector3d(0.0, 0.0, 0.02));
  WriteTrc(dir / "walk.trc", rec);
  ConvertOptions options;
  options.ik.filter.cutoff_hz = 0.0;
  options.marker_set = "plug_in_gait";
  options.ik.excluded_markers = {"LPSI"};
  const ConvertedTrial c = ConvertOneTrial({dir / "walk.trc", {}}, options, &model);
  const LineChart errors = TrialMarkerErrorChart(c);
  ASSERT_EQ(errors.panels.size(), 2u);
  EXPECT_EQ(errors.panels[0].title, "markers fitted");
  EXPECT_EQ(errors.panels[1].title.rfind("markers excluded from the fit", 0), 0u) << errors.panels[1].title;
  EXPECT_EQ(errors.panels[0].horizontal_lines.size(), 2u);  // the guidelines are for the fit
  EXPECT_TRUE(errors.panels[1].horizontal_lines.empty());
  for (int s = 0; s < 2; ++s) {  // RMS, max
    EXPECT_LT(errors.panels[0].series[s].y[40], 0.01);
    EXPECT_NEAR(errors.panels[1].series[s].y[40], 20.0, 0.01);
  }
  EXPECT_EQ(LayOutChart(errors).panels.size(), 2u);  // it lays out
}

// A joint held at 0 (--lock) is a flat line: its panel's title says it was held, a free joint's does not.
TEST(ConvertPictures, LockedJointsAreNamedHeldInTheirPanelTitle) {
  const auto dir = TempDir("convert_pictures_locked");
  const LegModel model = GenerateLegModel({});
  WriteTrc(dir / "walk.trc", test::SimulateMarkers(model, test::NoiseFreeMotion(MotionKind::kWalking, model), "walk.trc"));
  ConvertOptions options;
  options.marker_set = "plug_in_gait";
  options.ik.locked_joints = {"subtalar_angle_r", "subtalar_angle_l", "hip_rotation_l"};
  const ConvertedTrial c = ConvertOneTrial({dir / "walk.trc", {}}, options, &model);
  const LineChart angles = TrialAnglesChart(c);
  ASSERT_EQ(angles.panels.size(), 6u);
  EXPECT_EQ(angles.panels[0].title, "hip flexion");
  EXPECT_EQ(angles.panels[2].title, "hip rotation (internal +) (left held at 0)");
  EXPECT_EQ(angles.panels[3].title, "knee flexion");
  EXPECT_EQ(angles.panels[5].title, "subtalar inversion (held at 0)");
  EXPECT_EQ(angles.panels[5].series[0].y[40], 0.0);
  EXPECT_NE(angles.panels[4].series[0].y[40], 0.0);
}

}  // namespace
}  // namespace legtrack
