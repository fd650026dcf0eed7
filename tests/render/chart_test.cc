// Line charts (render/chart.h): nice ticks, the axis mapping against the drawn pixels, shaded ranges,
// dashed lines, NaN gaps, the legend, PNG bytes, and clear errors for bad specs.
#include "render/chart.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/atomic_file.h"
#include "core/image_file.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Bgr8 kRed = Bgr8::FromRgb(220, 0, 0);
const Bgr8 kBlue = Bgr8::FromRgb(0, 0, 220);
const Bgr8 kWhite = Bgr8::FromRgb(255, 255, 255);

int ColourDistance(const Bgr8& a, const Bgr8& b) {
  return std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b);
}
bool Near(const Bgr8& a, const Bgr8& b, int tolerance = 60) { return ColourDistance(a, b) <= tolerance; }

Bgr8 PixelAt(const ImageU8& image, double x, double y) {
  return image.Bgr(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
}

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

// One panel over [0, 10] x [0, 10], no grid: every non-background pixel inside is data.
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

ChartOptions NoGrid() {
  ChartOptions options;
  options.grid = false;
  return options;
}

TEST(Chart, NiceTicksUseOneTwoFiveSteps) {
  EXPECT_DOUBLE_EQ(NiceTickStep(0, 1.37, 8), 0.2);
  const std::vector<double> ticks = NiceTicks(0, 1.37, 8);
  ASSERT_EQ(ticks.size(), 7u);
  for (size_t i = 0; i < ticks.size(); ++i) EXPECT_NEAR(ticks[i], 0.2 * i, 1e-12);
  EXPECT_EQ(NiceTicks(-23.4, 31.2, 8), (std::vector<double>{-20, -10, 0, 10, 20, 30}));
  EXPECT_EQ(NiceTicks(0, 100, 6), (std::vector<double>{0, 20, 40, 60, 80, 100}));
  EXPECT_DOUBLE_EQ(NiceTickStep(0, 100, 5), 50.0);  // 20 would give 6 ticks
  EXPECT_DOUBLE_EQ(NiceTickStep(0.001, 0.0093, 5), 0.002);
  EXPECT_DOUBLE_EQ(NiceTickStep(0, 2.5, 8), 0.5);
  for (double lo : {-7.3, 0.0, 12.5}) {
    for (double span : {0.013, 1.0, 47.0, 1234.0}) {
      const double step = NiceTickStep(lo, lo + span, 8);
      const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-12));
      EXPECT_TRUE(std::abs(mantissa - 1) < 1e-9 || std::abs(mantissa - 2) < 1e-9 || std::abs(mantissa - 5) < 1e-9)
          << step;
      const std::vector<double> t = NiceTicks(lo, lo + span, 8);
      EXPECT_GE(t.size(), 2u);
      EXPECT_LE(t.size(), 8u);
    }
  }
  EXPECT_EQ(FormatChartTick(0.25, 0.05), "0.25");
  EXPECT_EQ(FormatChartTick(20, 10), "20");
  EXPECT_EQ(FormatChartTick(-1e-17, 10), "0");
  EXPECT_EQ(FormatChartTick(1.5, 0.5), "1.5");
}

TEST(Chart, AutomaticRangesCoverTheDataOnNiceTicks) {
  LineChart chart;
  ChartPanel panel;
  panel.series.push_back(Line({0.5, 1.0, 2.7}, {-13.0, kNaN, 41.0}, kRed));
  panel.horizontal_lines.push_back({50.0, "limit"});
  chart.panels.push_back(panel);
  const ChartLayout layout = LayOutChart(chart);
  ASSERT_EQ(layout.panels.size(), 1u);
  const ChartPanelLayout& p = layout.panels[0];
  EXPECT_DOUBLE_EQ(p.x_min, 0.5);  // x: the data's range exactly
  EXPECT_DOUBLE_EQ(p.x_max, 2.7);
  EXPECT_DOUBLE_EQ(p.y_min, -20.0);  // y: widened to ticks, the horizontal line included and not on
  EXPECT_DOUBLE_EQ(p.y_max, 60.0);   // the frame (50 would hide it)
  EXPECT_DOUBLE_EQ(p.y_ticks.front(), -20.0);
  EXPECT_DOUBLE_EQ(p.y_ticks.back(), 60.0);
  // y_include and min_y_span.
  LineChart errors;
  errors.panels.resize(1);
  errors.panels[0].series.push_back(Line({0, 1}, {7.2, 13.9}, kRed));
  errors.panels[0].y_include = {0.0};
  EXPECT_DOUBLE_EQ(LayOutChart(errors).panels[0].y_min, 0.0);
  EXPECT_DOUBLE_EQ(LayOutChart(errors).panels[0].y_max, 14.0);
  LineChart still;
  still.panels.resize(1);
  still.panels[0].series.push_back(Line({0, 1, 2}, {1e-7, -2e-7, 3e-7}, kRed));
  still.panels[0].min_y_span = 10.0;
  const ChartPanelLayout wide = LayOutChart(still).panels[0];
  EXPECT_DOUBLE_EQ(wide.y_min, -6.0);  // [-5, 5] about the middle, on ticks of 2
  EXPECT_DOUBLE_EQ(wide.y_max, 6.0);
  // No finite value at all: a unit range, not an error.
  LineChart empty;
  empty.panels.resize(1);
  empty.panels[0].series.push_back(Line({0, 1}, {kNaN, kNaN}, kRed));
  const ChartLayout e = LayOutChart(empty);
  EXPECT_DOUBLE_EQ(e.panels[0].y_min, 0.0);
  EXPECT_DOUBLE_EQ(e.panels[0].y_max, 1.0);
}

TEST(Chart, SeriesPixelsLandWhereTheAxisMappingSays) {
  LineChart chart = FixedChart();
  chart.panels[0].series.push_back(Line({0, 10}, {5, 5}, kRed));
  chart.panels[0].series.push_back(Line({0, 2, 4, 6, 8, 10}, {0, 2, 4, 6, 8, 10}, kBlue));
  const ChartOptions options = NoGrid();
  const ChartLayout layout = LayOutChart(chart, options);
  const ImageU8 image = DrawLineChart(chart, options);
  ASSERT_EQ(image.width, layout.width);
  ASSERT_EQ(image.height, layout.height);
  EXPECT_EQ(image.width, options.width);
  const ChartPanelLayout& p = layout.panels[0];
  EXPECT_DOUBLE_EQ(p.XToPixel(0), p.plot_left);
  EXPECT_DOUBLE_EQ(p.XToPixel(10), p.plot_right);
  EXPECT_DOUBLE_EQ(p.YToPixel(0), p.plot_bottom);
  EXPECT_DOUBLE_EQ(p.YToPixel(10), p.plot_top);
  for (double x : {1.3, 2.5, 7.1, 9.0}) {
    EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(x), p.YToPixel(5)), kRed)) << "red at x = " << x;
    EXPECT_EQ(PixelAt(image, p.XToPixel(x), p.YToPixel(5) - 6), kWhite) << "above red at x = " << x;
    EXPECT_EQ(PixelAt(image, p.XToPixel(x), p.YToPixel(5) + 6), kWhite) << "below red at x = " << x;
    if (std::abs(x - 5) > 1) {
      EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(x), p.YToPixel(x)), kBlue)) << "blue at x = " << x;
      EXPECT_EQ(PixelAt(image, p.XToPixel(x), p.YToPixel(x) - 8), kWhite) << "above blue at x = " << x;
    }
  }
  // Clipped to the plot area: nothing of the data outside the frame.
  LineChart outside = FixedChart();
  outside.panels[0].series.push_back(Line({-5, 15}, {12, 12}, kRed));  // above the y range
  const ImageU8 clipped = DrawLineChart(outside, options);
  const int row = static_cast<int>(std::lround(p.YToPixel(12)));
  for (int x = 0; x < clipped.width; ++x) EXPECT_FALSE(Near(clipped.Bgr(x, row), kRed, 100)) << x;
}

TEST(Chart, ShadedRangesFillTheirXIntervalBehindTheData) {
  LineChart chart = FixedChart();
  chart.panels[0].shaded.push_back({2.0, 4.0});
  chart.panels[0].shaded.push_back({7.5, 7.5});  // a point: still one pixel column
  chart.shaded_label = "flagged";
  chart.panels[0].series.push_back(Line({0, 10}, {5, 5}, kRed));
  ChartOptions options = NoGrid();
  const ChartLayout layout = LayOutChart(chart, options);
  const ImageU8 image = DrawLineChart(chart, options);
  const ChartPanelLayout& p = layout.panels[0];
  for (double y : {1.0, 8.0, 9.5}) {
    EXPECT_EQ(PixelAt(image, p.XToPixel(3.0), p.YToPixel(y)), options.shade_colour) << y;
    EXPECT_EQ(PixelAt(image, p.XToPixel(2.1), p.YToPixel(y)), options.shade_colour) << y;
    EXPECT_EQ(PixelAt(image, p.XToPixel(1.8), p.YToPixel(y)), kWhite) << y;
    EXPECT_EQ(PixelAt(image, p.XToPixel(4.2), p.YToPixel(y)), kWhite) << y;
    EXPECT_EQ(PixelAt(image, p.XToPixel(7.5), p.YToPixel(y)), options.shade_colour) << y;
  }
  EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(3.0), p.YToPixel(5)), kRed));  // the data stays on top
  // The legend lists the shaded ranges: the shade colour appears in the legend strip.
  ASSERT_GT(layout.legend_height, 0);
  int shade_pixels = 0;
  for (int y = layout.legend_top; y < layout.legend_top + layout.legend_height; ++y) {
    for (int x = 0; x < image.width; ++x) shade_pixels += image.Bgr(x, y) == options.shade_colour;
  }
  EXPECT_GT(shade_pixels, 100);
}

// Runs of pixels along a row of the plot area: (coloured, length) pairs.
std::vector<std::pair<bool, int>> Runs(const ImageU8& image, int row, int x0, int x1, const Bgr8& colour) {
  std::vector<std::pair<bool, int>> runs;
  for (int x = x0; x <= x1; ++x) {
    const bool on = Near(image.Bgr(x, row), colour, 150);
    if (runs.empty() || runs.back().first != on) runs.push_back({on, 0});
    ++runs.back().second;
  }
  return runs;
}

TEST(Chart, DashedLinesAlternateDashesAndGaps) {
  ChartOptions options = NoGrid();
  LineChart solid = FixedChart(), dashed = FixedChart();
  solid.panels[0].series.push_back(Line({0, 10}, {5, 5}, kRed));
  dashed.panels[0].series.push_back(Line({0, 10}, {5, 5}, kRed, true));
  dashed.panels[0].horizontal_lines.push_back({2.0, "", kBlue, true, 1});
  const ChartPanelLayout p = LayOutChart(dashed, options).panels[0];
  const int row = static_cast<int>(std::lround(p.YToPixel(5)));
  const int x0 = p.plot_left + 3, x1 = p.plot_right - 3;
  const auto solid_runs = Runs(DrawLineChart(solid, options), row, x0, x1, kRed);
  ASSERT_EQ(solid_runs.size(), 1u);
  EXPECT_TRUE(solid_runs[0].first);
  const ImageU8 image = DrawLineChart(dashed, options);
  const auto runs = Runs(image, row, x0, x1, kRed);
  const double period = options.dash_length + options.dash_gap;
  const int expected_dashes = static_cast<int>((x1 - x0) / period);
  int dashes = 0;
  for (size_t i = 1; i + 1 < runs.size(); ++i) {  // inner runs: whole dashes and gaps
    if (runs[i].first) {
      ++dashes;
      // A dash of dash_length, widened by the round caps of a 2-pixel line.
      EXPECT_NEAR(runs[i].second, options.dash_length + 2, 2) << i;
    } else {
      EXPECT_NEAR(runs[i].second, options.dash_gap - 2, 2) << i;
    }
  }
  EXPECT_NEAR(dashes, expected_dashes, 2);
  // The dashed horizontal line, one pixel thick.
  const auto line_runs = Runs(image, static_cast<int>(std::lround(p.YToPixel(2))), x0, x1, kBlue);
  EXPECT_NEAR(static_cast<int>(line_runs.size()), 2 * expected_dashes, 4);
}

TEST(Chart, NonFiniteValuesBreakTheLine) {
  LineChart chart = FixedChart();
  chart.panels[0].series.push_back(Line({0, 2, 4, 6, 8, 10}, {5, 5, 5, kNaN, 5, 5}, kRed));
  chart.panels[0].series.push_back(Line({}, {}, kBlue));                   // empty: nothing drawn, no error
  chart.panels[0].series.push_back(Line({1, kNaN, 3}, {8, 8, 8}, kBlue));  // a NaN x breaks it too
  const ChartOptions options = NoGrid();
  const ChartPanelLayout p = LayOutChart(chart, options).panels[0];
  const ImageU8 image = DrawLineChart(chart, options);
  EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(1), p.YToPixel(5)), kRed));
  EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(3), p.YToPixel(5)), kRed));
  EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(9), p.YToPixel(5)), kRed));
  for (double x : {4.5, 5.0, 6.0, 7.5}) EXPECT_EQ(PixelAt(image, p.XToPixel(x), p.YToPixel(5)), kWhite) << x;
  EXPECT_EQ(PixelAt(image, p.XToPixel(2), p.YToPixel(8)), kWhite);
  EXPECT_TRUE(Near(PixelAt(image, p.XToPixel(1), p.YToPixel(8)), kBlue, 200));  // the lone points are dots
}

TEST(Chart, GridOfPanelsTitleLegendAndPng) {
  LineChart chart;
  chart.title = "six panels";
  chart.x_label = "time (s)";
  chart.columns = 2;
  for (int i = 0; i < 6; ++i) {
    ChartPanel panel;
    panel.title = "panel " + std::to_string(i);
    panel.y_label = "deg";
    panel.series.push_back(Line({0, 1, 2}, {0, 10.0 * i, 5}, ChartColour(0), false, "right"));
    panel.series.push_back(Line({0, 1, 2}, {1, 2, 3}, ChartColour(1), true, "left, reference"));
    chart.panels.push_back(panel);
  }
  const ChartOptions options;
  const ChartLayout layout = LayOutChart(chart, options);
  ASSERT_EQ(layout.panels.size(), 6u);
  EXPECT_EQ(layout.height, layout.legend_top + layout.legend_height + 3 * options.panel_height + 4);
  EXPECT_LT(layout.panels[0].plot_right, layout.panels[1].plot_left);  // columns side by side
  EXPECT_LT(layout.panels[1].plot_bottom, layout.panels[3].plot_top);  // rows one below the other
  EXPECT_EQ(layout.panels[2].plot_left, layout.panels[0].plot_left);
  EXPECT_DOUBLE_EQ(layout.panels[5].y_max, 50.0);  // each panel its own y range
  EXPECT_DOUBLE_EQ(layout.panels[0].y_max, 5.0);
  const ImageU8 image = DrawLineChart(chart, options);
  // Two legend entries (one per distinct label), both colours in the strip.
  int colour_pixels[2] = {0, 0};
  for (int y = layout.legend_top; y < layout.legend_top + layout.legend_height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      for (int c = 0; c < 2; ++c) colour_pixels[c] += Near(image.Bgr(x, y), ChartColour(c), 30);
    }
  }
  EXPECT_GT(colour_pixels[0], 20);
  EXPECT_GT(colour_pixels[1], 10);
  // Text: dark pixels in the title row.
  int dark = 0;
  for (int y = 0; y < layout.legend_top; ++y) {
    for (int x = 0; x < image.width; ++x) dark += image.Bgr(x, y).r < 100;
  }
  EXPECT_GT(dark, 50);
  // PNG bytes decode to the same picture.
  const auto dir = test::TempDir("chart_png");
  WriteFileAtomically(dir / "chart.png", LineChartPng(chart, options));
  EXPECT_EQ(ReadStoredImageU8(dir / "chart.png", 3), image);
}

TEST(Chart, BadSpecsAreClearErrors) {
  LineChart none;
  none.title = "angles";
  EXPECT_NE(ErrorOf([&] { LayOutChart(none); }).find("chart 'angles': no panel"), std::string::npos);
  LineChart mismatch = FixedChart();
  mismatch.panels[0].series.push_back(Line({0, 1, 2}, {0, 1}, kRed, false, "knee"));
  const std::string e1 = ErrorOf([&] { DrawLineChart(mismatch); });
  EXPECT_NE(e1.find("panel 1 'panel', series 'knee'"), std::string::npos) << e1;
  EXPECT_NE(e1.find("x has 3 values and y 2"), std::string::npos) << e1;
  LineChart half = FixedChart();
  half.panels[0].y_max = kNaN;
  EXPECT_NE(ErrorOf([&] { LayOutChart(half); }).find("only one of y_min and y_max"), std::string::npos);
  LineChart reversed = FixedChart();
  reversed.x_min = 3;
  reversed.x_max = 1;
  EXPECT_NE(ErrorOf([&] { LayOutChart(reversed); }).find("x_min < x_max"), std::string::npos);
  LineChart shade = FixedChart();
  shade.panels[0].shaded.push_back({4, 2});
  EXPECT_NE(ErrorOf([&] { LayOutChart(shade); }).find("x_begin <= x_end"), std::string::npos);
  LineChart columns = FixedChart();
  columns.columns = 0;
  EXPECT_NE(ErrorOf([&] { LayOutChart(columns); }).find("columns = 0"), std::string::npos);
  ChartOptions tiny;
  tiny.width = 50;
  EXPECT_NE(ErrorOf([&] { LayOutChart(FixedChart(), tiny); }).find("width"), std::string::npos);
  LineChart crowded = FixedChart();
  crowded.columns = 12;
  crowded.panels.resize(12, crowded.panels[0]);
  const std::string e2 = ErrorOf([&] { LayOutChart(crowded); });
  EXPECT_NE(e2.find("too small"), std::string::npos) << e2;
  EXPECT_NE(e2.find("fewer columns"), std::string::npos) << e2;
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
