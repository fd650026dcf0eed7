// legtrack-convert's pictures (capture/convert_charts.h drawn by legtrack-plot): both PNGs and their
// chart specs written for a simulated trial with flagged frames and a reference, what they show (the
// chart specs), the pictures decodable at the charts' width with the flagged frames shaded.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <utility>

#include "capture/convert.h"
#include "capture/convert_charts.h"
#include "capture/trc.h"
#include "core/image_file.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/motion.h"
#include "model/motion_io.h"
#include "render/chart.h"
#include "render/chart_plot.h"
#include "tests/capture/simulated_trials.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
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
  // legtrack-plot of this build (ctest's LEGTRACK_BIN) draws the pictures.
  test::ExpectLabel({"e2e"}, "runs legtrack-plot");
  const char* bin = std::getenv("LEGTRACK_BIN");
  setenv("LEGTRACK_PLOT", (fs::absolute(bin ? fs::path(bin) : fs::path("bin")) / "legtrack-plot").c_str(), 1);
  options.draw_charts = PlotLineCharts;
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

  // The files: the specs beside the pictures hold exactly these charts, the pictures decode at the
  // charts' width, and the angles' picture shows the flagged frames' shading.
  for (const auto& [name, chart] : {std::pair{"walk_angles", &angles}, std::pair{"walk_marker_errors", &errors}}) {
    const LineChart kept = ReadLineChartYaml(dir / "out" / (std::string(name) + ".chart.yaml"));
    EXPECT_EQ(kept.title, chart->title);
    ASSERT_EQ(kept.panels.size(), chart->panels.size()) << name;
    for (size_t p = 0; p < kept.panels.size(); ++p) {
      EXPECT_EQ(kept.panels[p].title, chart->panels[p].title);
      ASSERT_EQ(kept.panels[p].series.size(), chart->panels[p].series.size()) << name << " " << p;
      ASSERT_EQ(kept.panels[p].shaded.size(), chart->panels[p].shaded.size());
      if (!kept.panels[p].shaded.empty()) {
        EXPECT_EQ(kept.panels[p].shaded[0].x_begin, chart->panels[p].shaded[0].x_begin);
      }
      for (size_t i = 0; i < kept.panels[p].series.size(); ++i) {
        const ChartSeries& a = kept.panels[p].series[i];
        const ChartSeries& b = chart->panels[p].series[i];
        EXPECT_EQ(a.label, b.label);
        EXPECT_EQ(a.colour, b.colour);
        EXPECT_EQ(a.dashed, b.dashed);
        ASSERT_EQ(a.y.size(), b.y.size());
        for (size_t k = 0; k < a.y.size(); ++k) {
          if (std::isnan(b.y[k])) {
            EXPECT_TRUE(std::isnan(a.y[k])) << name << " " << p << " " << i << " " << k;
          } else {
            EXPECT_EQ(a.y[k], b.y[k]) << name << " " << p << " " << i << " " << k;
          }
        }
      }
    }
  }
  const ImageU8 angles_png = ReadImageU8(dir / "out" / "walk_angles.png", ColorMode::kBgr);
  const ImageU8 errors_png = ReadImageU8(dir / "out" / "walk_marker_errors.png", ColorMode::kBgr);
  EXPECT_EQ(angles_png.width, 1200);
  EXPECT_GT(angles_png.height, 3 * 300);  // three rows of panels under the title and legend
  EXPECT_LT(angles_png.height, 3 * 300 + 200);
  EXPECT_EQ(errors_png.width, 1200);
  EXPECT_GT(errors_png.height, 300);
  EXPECT_LT(errors_png.height, 300 + 200);
  int shaded = 0;  // legtrack-plot's shade colour: frames 20-25 of 120 in every panel
  for (int y = 0; y < angles_png.height; ++y) {
    for (int x = 0; x < angles_png.width; ++x) shaded += angles_png.Bgr(x, y) == Bgr8::FromRgb(215, 215, 215);
  }
  EXPECT_GT(shaded, 6 * 1000);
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
  EXPECT_NO_THROW(ValidateLineChart(errors));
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
