// Line charts (render/chart.h, render/chart_plot.h): the spec file's round trip and its clear errors,
// legtrack-plot's pictures, ranges and bad-spec errors, what a failed or impossible drawing leaves,
// and the legend strips (render/legend_strip.h).
#include "render/chart.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "core/atomic_file.h"
#include "core/image_file.h"
#include "core/output_transaction.h"
#include "render/chart_plot.h"
#include "render/legend_strip.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
using test::ErrorOf;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Bgr8 kRed = Bgr8::FromRgb(220, 0, 0);
const Bgr8 kBlue = Bgr8::FromRgb(0, 0, 220);
const Bgr8 kWhite = Bgr8::FromRgb(255, 255, 255);
const Bgr8 kShade = Bgr8::FromRgb(215, 215, 215);  // legtrack-plot's shaded ranges

ChartSeries Line(const std::vector<double>& x, const std::vector<double>& y, const Bgr8& colour, bool dashed = false,
                 const std::string& label = "") {
  ChartSeries s;
  s.x = x;
  s.y = y;
  s.colour = colour;
  s.dashed = dashed;
  s.label = label;
  return s;
}

// One panel over [0, 10] x [0, 10].
LineChart FixedChart() {
  LineChart chart;
  chart.title = "test";
  chart.x_label = "x";
  chart.x_min = 0;
  chart.x_max = 10;
  ChartPanel panel;
  panel.title = "panel";
  panel.y_label = "y";
  panel.y_min = 0;
  panel.y_max = 10;
  chart.panels.push_back(panel);
  return chart;
}

// Every field set, NaN and infinities in the data.
LineChart FullChart() {
  LineChart chart;
  chart.title = "walk.trc: joint angles (deg)";
  chart.x_label = "time (s)";
  chart.shaded_label = "flagged frames";
  chart.columns = 2;
  chart.width = 900;
  chart.panel_height = 250;
  chart.x_min = -0.5;
  chart.x_max = 3.25;
  ChartPanel a;
  a.title = "knee flexion (held at 0)";
  a.y_label = "deg";
  a.series.push_back(Line({0, 0.1, 0.2, 0.3}, {1.5, kNaN, -2.25e-7, 1e20}, kRed, false, "right"));
  a.series.push_back(Line({0, 1}, {std::numeric_limits<double>::infinity(), 3}, kBlue, true, "right, reference"));
  a.series.back().thickness = 3;
  a.horizontal_lines.push_back({20.0, "RMS guideline 2 cm", kBlue, true, 1});
  a.shaded = {{0.05, 0.15}, {2.0, 2.5}};
  a.y_include = {0.0, -1.0};
  a.min_y_span = 10.0;
  ChartPanel b;
  b.title = "fixed";
  b.y_min = -3;
  b.y_max = 7.5;
  chart.panels = {a, b, ChartPanel{}};
  return chart;
}

void ExpectSameNumbers(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::isnan(a[i])) {
      EXPECT_TRUE(std::isnan(b[i])) << i;
    } else {
      EXPECT_EQ(a[i], b[i]) << i;  // exactly: shortest round-trip text
    }
  }
}

TEST(Chart, TheSpecFileRoundTripsEveryField) {
  const LineChart chart = FullChart();
  const fs::path path = test::TempDir("spec") / "angles.chart.yaml";
  WriteLineChartYaml(path, chart);
  const std::string text = test::ReadBytes(path);
  EXPECT_NE(text.find("format: legtrack-line-chart 1"), std::string::npos) << text;
  EXPECT_NE(text.find(".nan"), std::string::npos);
  EXPECT_NE(text.find("\"#dc0000\""), std::string::npos);  // kRed as #rrggbb
  const LineChart back = ReadLineChartYaml(path);
  EXPECT_EQ(back.title, chart.title);
  EXPECT_EQ(back.x_label, chart.x_label);
  EXPECT_EQ(back.shaded_label, chart.shaded_label);
  EXPECT_EQ(back.columns, 2);
  EXPECT_EQ(back.width, 900);
  EXPECT_EQ(back.panel_height, 250);
  EXPECT_EQ(back.x_min, -0.5);
  EXPECT_EQ(back.x_max, 3.25);
  ASSERT_EQ(back.panels.size(), 3u);
  const ChartPanel& a = back.panels[0];
  EXPECT_EQ(a.title, "knee flexion (held at 0)");
  EXPECT_EQ(a.y_label, "deg");
  EXPECT_TRUE(std::isnan(a.y_min) && std::isnan(a.y_max));
  EXPECT_EQ(a.y_include, (std::vector<double>{0.0, -1.0}));
  EXPECT_EQ(a.min_y_span, 10.0);
  ASSERT_EQ(a.series.size(), 2u);
  for (size_t s = 0; s < 2; ++s) {
    EXPECT_EQ(a.series[s].label, chart.panels[0].series[s].label);
    EXPECT_EQ(a.series[s].colour, chart.panels[0].series[s].colour);
    EXPECT_EQ(a.series[s].dashed, chart.panels[0].series[s].dashed);
    EXPECT_EQ(a.series[s].thickness, chart.panels[0].series[s].thickness);
    ExpectSameNumbers(a.series[s].x, chart.panels[0].series[s].x);
    ExpectSameNumbers(a.series[s].y, chart.panels[0].series[s].y);
  }
  ASSERT_EQ(a.horizontal_lines.size(), 1u);
  EXPECT_EQ(a.horizontal_lines[0].y, 20.0);
  EXPECT_EQ(a.horizontal_lines[0].label, "RMS guideline 2 cm");
  EXPECT_EQ(a.horizontal_lines[0].colour, kBlue);
  EXPECT_TRUE(a.horizontal_lines[0].dashed);
  ASSERT_EQ(a.shaded.size(), 2u);
  EXPECT_EQ(a.shaded[1].x_begin, 2.0);
  EXPECT_EQ(a.shaded[1].x_end, 2.5);
  EXPECT_EQ(back.panels[1].y_min, -3.0);
  EXPECT_EQ(back.panels[1].y_max, 7.5);
  EXPECT_TRUE(back.panels[2].series.empty());
  EXPECT_EQ(ChartSpecPath("out/knees.png"), fs::path("out/knees.chart.yaml"));
}

TEST(Chart, BadSpecsAreClearErrors) {
  LineChart none;
  none.title = "angles";
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(none); }).find("chart 'angles': no panel"), std::string::npos);
  LineChart mismatch = FixedChart();
  mismatch.panels[0].series.push_back(Line({0, 1, 2}, {0, 1}, kRed, false, "knee"));
  const std::string e1 = ErrorOf([&] { LineChartYaml(mismatch); });
  EXPECT_NE(e1.find("panel 1 'panel', series 'knee'"), std::string::npos) << e1;
  EXPECT_NE(e1.find("x has 3 values and y 2"), std::string::npos) << e1;
  LineChart half = FixedChart();
  half.panels[0].y_max = kNaN;
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(half); }).find("only one of y_min and y_max"), std::string::npos);
  LineChart reversed = FixedChart();
  reversed.x_min = 3;
  reversed.x_max = 1;
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(reversed); }).find("x_min < x_max"), std::string::npos);
  LineChart shade = FixedChart();
  shade.panels[0].shaded.push_back({4, 2});
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(shade); }).find("x_begin <= x_end"), std::string::npos);
  LineChart columns = FixedChart();
  columns.columns = 0;
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(columns); }).find("columns = 0"), std::string::npos);
  LineChart tiny = FixedChart();
  tiny.width = 50;
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(tiny); }).find("width"), std::string::npos);
  LineChart crowded = FixedChart();
  crowded.columns = 13;
  crowded.panels.resize(13, crowded.panels[0]);
  const std::string e2 = ErrorOf([&] { ValidateLineChart(crowded); });
  EXPECT_NE(e2.find("too small"), std::string::npos) << e2;
  EXPECT_NE(e2.find("fewer columns"), std::string::npos) << e2;
  LineChart thin = FixedChart();
  thin.panels[0].series.push_back(Line({0}, {0}, kRed, false, "knee"));
  thin.panels[0].series[0].thickness = 0;
  EXPECT_NE(ErrorOf([&] { ValidateLineChart(thin); }).find("thickness 0, expected >= 1"), std::string::npos);
}

TEST(Chart, AMalformedSpecFileIsAnErrorNamingTheLineAndKey) {
  const fs::path dir = test::TempDir("bad_spec");
  WriteLineChartYaml(dir / "good.chart.yaml", FixedChart());
  std::string text = test::ReadBytes(dir / "good.chart.yaml");
  const size_t at = text.find("columns: 1");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, 10, "columns: two");
  test::WriteBytes(dir / "bad.chart.yaml", text);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  const std::string e = ErrorOf([&] { ReadLineChartYaml(dir / "bad.chart.yaml"); });
  EXPECT_NE(e.find("bad.chart.yaml:" + std::to_string(line)), std::string::npos) << e;
  EXPECT_NE(e.find("columns"), std::string::npos) << e;
  // A series with a colour that is not one.
  LineChart coloured = FixedChart();
  coloured.panels[0].series.push_back(Line({0, 1}, {1, 2}, kRed));
  WriteLineChartYaml(dir / "colour.chart.yaml", coloured);
  text = test::ReadBytes(dir / "colour.chart.yaml");
  text.replace(text.find("\"#dc0000\""), 9, "red");
  test::WriteBytes(dir / "colour.chart.yaml", text);
  const std::string e2 = ErrorOf([&] { ReadLineChartYaml(dir / "colour.chart.yaml"); });
  EXPECT_NE(e2.find("colour.chart.yaml:"), std::string::npos) << e2;
  EXPECT_NE(e2.find("'red' is not a colour"), std::string::npos) << e2;
}

// ---- legtrack-plot (runs the built script: E2E) ---------------------------------------------------

// The legtrack-plot of this build (ctest's LEGTRACK_BIN) for PlotLineCharts.
void UseTheBuiltPlotter() {
  test::ExpectLabel({"e2e"}, "runs legtrack-plot");
  const char* bin = std::getenv("LEGTRACK_BIN");
  setenv("LEGTRACK_PLOT", (fs::absolute(bin ? fs::path(bin) : fs::path("bin")) / "legtrack-plot").c_str(), 1);
}

int CountNear(const ImageU8& image, const Bgr8& colour, int tolerance) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const Bgr8 c = image.Bgr(x, y);
      n += std::abs(c.r - colour.r) + std::abs(c.g - colour.g) + std::abs(c.b - colour.b) <= tolerance;
    }
  }
  return n;
}

std::vector<std::string> FilesIn(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(ChartPlot, PicturesOfTheChartsWidthWithTheirDataShadingAndSpecBeside) {
  UseTheBuiltPlotter();
  const fs::path dir = test::TempDir("plot");
  LineChart chart = FixedChart();
  chart.panels[0].series.push_back(Line({0, 10}, {5, 5}, kRed, false, "flat"));
  chart.panels[0].shaded.push_back({2, 4});
  LineChart two = FullChart();
  ASSERT_TRUE(PlotLineCharts({{chart, dir / "one.png"}, {two, dir / "two.png"}}));
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"one.chart.yaml", "one.png", "two.chart.yaml", "two.png"}));
  const ImageU8 one = ReadImageU8(dir / "one.png", ColorMode::kBgr);
  EXPECT_EQ(one.width, 1200);
  EXPECT_GT(one.height, 300);
  EXPECT_LT(one.height, 450);
  EXPECT_GT(CountNear(one, kRed, 60), 1000);    // the line, 2 px over most of 1100 px
  EXPECT_GT(CountNear(one, kShade, 6), 10000);  // a fifth of the plot area shaded
  const ImageU8 picture_two = ReadImageU8(dir / "two.png", ColorMode::kBgr);
  EXPECT_EQ(picture_two.width, 900);
  EXPECT_GT(picture_two.height, 2 * 250);  // two rows of 250 px and the header
  EXPECT_EQ(ReadLineChartYaml(dir / "two.chart.yaml").panels.size(), 3u);
}

TEST(ChartPlot, AutomaticRangesCoverTheDataOnNiceTicks) {
  UseTheBuiltPlotter();
  const fs::path dir = test::TempDir("ranges");
  // Each panel's x_min x_max y_min y_max as legtrack-plot computes them.
  auto ranges = [&](const LineChart& chart) {
    WriteLineChartYaml(dir / "chart.yaml", chart);
    const int code = test::RunTool("legtrack-plot", "--ranges " + (dir / "chart.yaml").string() + " > " +
                                                        (dir / "ranges.txt").string(),
                                   dir / "stderr.txt");
    EXPECT_EQ(code, 0) << test::ReadBytes(dir / "stderr.txt");
    std::istringstream in(test::ReadBytes(dir / "ranges.txt"));
    std::vector<double> values;
    for (double v; in >> v;) values.push_back(v);
    return values;
  };
  LineChart chart;
  ChartPanel panel;
  panel.series.push_back(Line({0.5, 1.0, 2.7}, {-13.0, kNaN, 41.0}, kRed));
  panel.horizontal_lines.push_back({50.0, "limit"});
  chart.panels.push_back(panel);
  // x: the data's range exactly; y: widened to ticks, the horizontal line included and not on the
  // frame (50 would hide it).
  EXPECT_EQ(ranges(chart), (std::vector<double>{0.5, 2.7, -20.0, 60.0}));
  // y_include and min_y_span.
  LineChart errors;
  errors.panels.resize(1);
  errors.panels[0].series.push_back(Line({0, 1}, {7.2, 13.9}, kRed));
  errors.panels[0].y_include = {0.0};
  EXPECT_EQ(ranges(errors), (std::vector<double>{0.0, 1.0, 0.0, 14.0}));
  LineChart still;
  still.panels.resize(1);
  still.panels[0].series.push_back(Line({0, 1, 2}, {1e-7, -2e-7, 3e-7}, kRed));
  still.panels[0].min_y_span = 10.0;
  const std::vector<double> wide = ranges(still);
  ASSERT_EQ(wide.size(), 4u);
  EXPECT_DOUBLE_EQ(wide[2], -6.0);  // [-5, 5] about the middle, on ticks of 2
  EXPECT_DOUBLE_EQ(wide[3], 6.0);
  // No finite value at all: a unit range, not an error.
  LineChart empty;
  empty.panels.resize(1);
  empty.panels[0].series.push_back(Line({0, 1}, {kNaN, kNaN}, kRed));
  EXPECT_EQ(ranges(empty), (std::vector<double>{0.0, 1.0, 0.0, 1.0}));
}

TEST(ChartPlot, ABadSpecExitsWithTwoNamingTheFileLineAndFieldAndWritesNothing) {
  test::ExpectLabel({"e2e"}, "runs legtrack-plot");
  const fs::path dir = test::TempDir("plot_bad");
  LineChart chart = FixedChart();
  chart.panels[0].series.push_back(Line({0, 1, 2}, {0, 1, 2}, kRed, false, "knee"));
  WriteLineChartYaml(dir / "good.chart.yaml", chart);
  std::string text = test::ReadBytes(dir / "good.chart.yaml");
  const size_t at = text.find("y: [0, 1, 2]");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, 12, "y: [0, 1]");
  test::WriteBytes(dir / "bad.chart.yaml", text);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  // Two pairs: the good one is not drawn either (every spec is checked first).
  const std::string args = (dir / "good.chart.yaml").string() + " " + (dir / "good.png").string() + " " +
                           (dir / "bad.chart.yaml").string() + " " + (dir / "bad.png").string();
  EXPECT_EQ(test::RunTool("legtrack-plot", args, dir / "stderr.txt"), 2);
  const std::string e = test::ReadBytes(dir / "stderr.txt");
  EXPECT_NE(e.find((dir / "bad.chart.yaml").string() + ":" + std::to_string(line)), std::string::npos) << e;
  EXPECT_NE(e.find("field 'panels[0].series[0].y'"), std::string::npos) << e;
  EXPECT_NE(e.find("x has 3 values and y 2"), std::string::npos) << e;
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"bad.chart.yaml", "good.chart.yaml", "stderr.txt"}));
  // An unknown field, a wrong format line, a colour that is not one.
  test::WriteBytes(dir / "bad.chart.yaml", test::ReadBytes(dir / "good.chart.yaml") + "colour_scheme: dark\n");
  EXPECT_EQ(test::RunTool("legtrack-plot", (dir / "bad.chart.yaml").string() + " " + (dir / "bad.png").string(),
                          dir / "stderr.txt"),
            2);
  EXPECT_NE(test::ReadBytes(dir / "stderr.txt").find("field 'colour_scheme': unknown field"), std::string::npos)
      << test::ReadBytes(dir / "stderr.txt");
  text = test::ReadBytes(dir / "good.chart.yaml");
  text.replace(text.find("\"#dc0000\""), 9, "\"red\"");
  test::WriteBytes(dir / "bad.chart.yaml", text);
  EXPECT_EQ(test::RunTool("legtrack-plot", (dir / "bad.chart.yaml").string() + " " + (dir / "bad.png").string(),
                          dir / "stderr.txt"),
            2);
  EXPECT_NE(test::ReadBytes(dir / "stderr.txt").find("field 'panels[0].series[0].colour': 'red' is not a colour"),
            std::string::npos)
      << test::ReadBytes(dir / "stderr.txt");
  EXPECT_FALSE(fs::exists(dir / "bad.png"));
}

// Pictures are secondary: without a plotter that runs, the specs are written and the result says the
// pictures are not; a plotter that fails otherwise is an error, and inside a transaction nothing is
// left.
TEST(ChartPlot, WithoutAWorkingPlotterTheSpecsStayAndAFailureLeavesNothing) {
  test::ExpectLabel({"e2e"}, "runs a plotter");
  const fs::path dir = test::TempDir("plot_missing");
  const LineChart chart = FixedChart();
  setenv("LEGTRACK_PLOT", (dir / "no-such-plotter").c_str(), 1);
  EXPECT_FALSE(PlotLineCharts({{chart, dir / "a.png"}}));
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"a.chart.yaml"}));
  fs::remove(dir / "a.chart.yaml");
  // A plotter without matplotlib (exit 3).
  test::WriteBytes(dir / "plot3.sh", "#!/bin/sh\necho 'error: needs python3-matplotlib' >&2\nexit 3\n");
  fs::permissions(dir / "plot3.sh", fs::perms::owner_all);
  setenv("LEGTRACK_PLOT", (dir / "plot3.sh").c_str(), 1);
  EXPECT_FALSE(PlotLineCharts({{chart, dir / "b.png"}}));
  EXPECT_TRUE(fs::is_regular_file(dir / "b.chart.yaml"));
  EXPECT_FALSE(fs::exists(dir / "b.png"));
  fs::remove(dir / "b.chart.yaml");
  // A plotter that fails: an error naming the picture, and the transaction keeps nothing.
  test::WriteBytes(dir / "plot1.sh", "#!/bin/sh\necho 'Traceback: something broke' >&2\nexit 1\n");
  fs::permissions(dir / "plot1.sh", fs::perms::owner_all);
  setenv("LEGTRACK_PLOT", (dir / "plot1.sh").c_str(), 1);
  {
    OutputTransaction transaction;
    const std::string e = ErrorOf([&] { PlotLineCharts({{chart, dir / "c.png"}}); });
    EXPECT_NE(e.find((dir / "c.png").string()), std::string::npos) << e;
    EXPECT_NE(e.find("exit code 1"), std::string::npos) << e;
    EXPECT_NE(e.find("something broke"), std::string::npos) << e;
  }
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"plot1.sh", "plot3.sh"}));
  // A bad chart: an error before anything is written.
  LineChart bad = FixedChart();
  bad.columns = 0;
  EXPECT_NE(ErrorOf([&] { PlotLineCharts({{chart, dir / "d.png"}, {bad, dir / "e.png"}}); }).find("columns = 0"),
            std::string::npos);
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"plot1.sh", "plot3.sh"}));
}

TEST(ChartPlot, InsideAnUncommittedTransactionTheDrawnPictureIsNotLeft) {
  UseTheBuiltPlotter();
  const fs::path dir = test::TempDir("plot_transaction");
  test::WriteBytes(dir / "knees.png", "an earlier picture");
  {
    OutputTransaction transaction;
    ASSERT_TRUE(PlotLineCharts({{FixedChart(), dir / "knees.png"}}));
    EXPECT_EQ(transaction.num_pending(), 2u);                          // the spec and the picture
    EXPECT_EQ(test::ReadBytes(dir / "knees.png"), "an earlier picture");  // not yet
  }
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"knees.png"}));
  EXPECT_EQ(test::ReadBytes(dir / "knees.png"), "an earlier picture");
  {
    OutputTransaction transaction;
    ASSERT_TRUE(PlotLineCharts({{FixedChart(), dir / "knees.png"}}));
    transaction.Commit();
  }
  EXPECT_EQ(FilesIn(dir), (std::vector<std::string>{"knees.chart.yaml", "knees.png"}));
  EXPECT_EQ(ReadImageU8(dir / "knees.png", ColorMode::kBgr).width, 1200);
}

// ---- Legend strips --------------------------------------------------------------------------------

int CountExactly(const ImageU8& image, const Bgr8& colour) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += image.Bgr(x, y) == colour;
  }
  return n;
}

TEST(LegendStrip, ItemsWrapIntoRowsAndTheStripWidensForTheWidestItem) {
  const std::vector<LegendItem> items = {{"right", kRed}, {"left", kBlue}, {"a note on the rows", {}, false}};
  const ImageU8 wide = DrawLegendStrip(items, 1000);
  EXPECT_EQ(wide.width, 1000);
  const ImageU8 narrow = DrawLegendStrip(items, 60);  // narrower than "a note on the rows"
  EXPECT_GT(narrow.width, 60);
  EXPECT_LT(narrow.width, 300);
  EXPECT_GT(narrow.height, wide.height + wide.height / 2);  // two rows or more against one
  for (const ImageU8* strip : {&wide, &narrow}) {
    EXPECT_GE(CountExactly(*strip, kRed), 36);  // the swatches, at least 6 x 6
    EXPECT_GE(CountExactly(*strip, kBlue), 36);
    // The margin: the edges are background.
    int edge = 0;
    for (int x = 0; x < strip->width; ++x) edge += !(strip->Bgr(x, 0) == kWhite) + !(strip->Bgr(x, strip->height - 1) == kWhite);
    for (int y = 0; y < strip->height; ++y) edge += !(strip->Bgr(0, y) == kWhite) + !(strip->Bgr(strip->width - 1, y) == kWhite);
    EXPECT_EQ(edge, 0);
  }
  // Larger labels, a taller strip.
  LegendStripOptions big;
  big.font_scale = 1.5;
  EXPECT_GT(DrawLegendStrip(items, 1000, big).height, 2 * wide.height);
  EXPECT_EQ(DrawLegendStrip({}, 100).width, 0);
  big.font_scale = 0;
  EXPECT_NE(ErrorOf([&] { DrawLegendStrip(items, 100, big); }).find("LegendStripOptions.font_scale = "), std::string::npos);
  EXPECT_NE(ErrorOf([&] { DrawLegendStrip(items, 0); }).find("legend width"), std::string::npos);
}

}  // namespace
}  // namespace legtrack
