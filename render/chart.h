// Line charts for people: a chart is data (panels of series, shaded x-ranges, horizontal reference
// lines, axis labels, a legend) that a stage fills and keeps as a chart spec file beside its picture;
// legtrack-plot (scripts/legtrack_plot.py, matplotlib) draws the picture from that file, the project's
// one way to draw a plot (render/chart_plot.h runs it). Used by legtrack-convert (per-trial angles and
// marker errors) and legtrack-evaluate (the knees against the reference, the joint errors).
//
// Plain data and its file (no OpenCV, nothing drawn here): in legtrack::render.
//
// Geometry: the picture is `width` pixels wide; panels fill a grid of `columns` columns, each cell
// `panel_height` pixels high, below the chart title and the legend. All panels share the x range;
// each panel has its own y range.
//
// The spec file (WriteLineChartYaml; YAML, one chart):
//   format: legtrack-line-chart 1
//   title, x_label, shaded_label: text ("" = none)
//   columns, width, panel_height: integers (panels per row; picture width and cell height in pixels)
//   x_min, x_max: numbers, both or neither (absent: the data's x range)
//   panels: a list, filled row by row; each
//     title, y_label: text
//     y_min, y_max: numbers, both or neither (absent: automatic, see ChartPanel)
//     y_include: [numbers]   min_y_span: number
//     shaded: [[x_begin, x_end], ...]
//     horizontal_lines: [{y, label, colour, dashed, thickness}, ...]
//     series: [{label, colour, dashed, thickness, x: [...], y: [...]}, ...]
// Colours are "#rrggbb", thickness in pixels, numbers in shortest round-trip form with `.nan` (a
// missing value: it breaks the line), `.inf` and `-.inf`.
#pragma once

#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/image.h"

namespace legtrack {

// One polyline. Points with a non-finite x or y are skipped and break the line (no segment is drawn
// across them): NaN marks "no value" (a flagged frame, a missing marker).
struct ChartSeries {
  std::string label;         // legend text; empty = not in the legend
  std::vector<double> x, y;  // same length
  Bgr8 colour = Bgr8::FromRgb(31, 119, 180);
  bool dashed = false;
  int thickness = 2;  // pixels, >= 1
};

// A horizontal line across the plot area at value y (e.g. a guideline), labelled at its right end.
struct ChartHorizontalLine {
  double y = 0.0;
  std::string label;  // drawn above the line at the right end of the plot area; empty = none
  Bgr8 colour = Bgr8::FromRgb(90, 90, 90);
  bool dashed = true;
  int thickness = 1;
};

// The x-interval [x_begin, x_end] shaded grey behind the data (e.g. flagged frames). x_begin <= x_end;
// parts outside the x range are clipped.
struct ChartShadedRange {
  double x_begin = 0.0;
  double x_end = 0.0;
};

struct ChartPanel {
  std::string title;    // above the plot area, left-aligned
  std::string y_label;  // along the left edge (rotated)
  std::vector<ChartSeries> series;
  std::vector<ChartHorizontalLine> horizontal_lines;
  std::vector<ChartShadedRange> shaded;
  // The y range; NaN (default) = automatic: from the finite data, the horizontal lines and
  // `y_include`, at least `min_y_span` wide (widened about its middle), then widened to the enclosing
  // nice ticks (steps of 1, 2 or 5 x 10^k, at most 8 ticks), and by one more tick where a horizontal
  // line would fall on the frame. Give both or neither; y_min < y_max.
  double y_min = std::numeric_limits<double>::quiet_NaN();
  double y_max = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> y_include;  // values the automatic range covers (e.g. 0 for errors); default none
  double min_y_span = 0.0;        // smallest automatic span (>= 0; e.g. so that a locked angle stays flat)
};

struct LineChart {
  std::string title;               // centred at the top; empty = no title row
  std::string x_label;             // below every panel of the bottom row
  std::vector<ChartPanel> panels;  // at least one; filled row by row
  int columns = 1;                 // panels per row, >= 1, at most width / 100
  // Legend text of the shaded ranges (a grey swatch in the legend); empty = not in the legend.
  std::string shaded_label;
  // The x range shared by every panel; NaN (default) = the finite data's x range, exactly (not widened:
  // a time axis starts at the first frame). Give both or neither; x_min < x_max.
  double x_min = std::numeric_limits<double>::quiet_NaN();
  double x_max = std::numeric_limits<double>::quiet_NaN();
  int width = 1200;        // picture width, pixels (>= 200)
  int panel_height = 300;  // height of one grid cell, pixels (>= 100)
};

// InputError naming the chart (its title), the panel and the series for a bad spec: no panel,
// columns < 1 or too many for the width, width or panel_height too small, x and y of different
// lengths, only one of x_min/x_max (y_min/y_max) given or min >= max, a non-finite explicit range,
// a negative or non-finite min_y_span, a non-finite y_include value or horizontal line, x_begin >
// x_end, thickness < 1.
void ValidateLineChart(const LineChart& chart);

// Palette for series (Tableau 10): index modulo 10.
Bgr8 ChartColour(int index);

// The spec file of `chart` (the format above). ValidateLineChart first.
std::string LineChartYaml(const LineChart& chart);
// LineChartYaml written with WriteFileAtomically (so inside an OutputTransaction, at its Commit()).
void WriteLineChartYaml(const std::filesystem::path& path, const LineChart& chart);
// A spec file read back; InputError naming the file, line and key for a malformed one (and
// ValidateLineChart's).
LineChart ReadLineChartYaml(const std::filesystem::path& path);

// The spec file kept beside a picture: "knees.png" -> "knees.chart.yaml".
std::filesystem::path ChartSpecPath(const std::filesystem::path& png);

// One chart and the picture file it is drawn into (render/chart_plot.h PlotLineCharts).
struct ChartPicture {
  LineChart chart;
  std::filesystem::path png;
};

}  // namespace legtrack
