// Line charts for people: a chart is data (panels of series, shaded x-ranges, horizontal reference
// lines, axis labels, a legend), laid out and drawn with OpenCV's antialiased lines and Hershey text.
// Used by legtrack-convert for its per-trial angle and marker-error pictures; meant for any "values
// against time" picture (the tracker's angles against ground truth).
//
// The spec structs are plain data that any library may fill (no OpenCV here, nothing to link); the
// functions are in legtrack::render_io (render/chart.cc), which links OpenCV: link it only where
// pictures are drawn.
//
// Geometry: the picture is `options.width` pixels wide; panels fill a grid of `columns` columns, each
// cell `options.panel_height` pixels high, below the chart title and the legend strip. Inside a cell
// the plot area (where data goes) leaves room for the panel title, the tick labels and the axis labels.
// Pixel coordinates follow core/image.h (pixel centres at integers, y down). All panels share the x
// range; each panel has its own y range.
#pragma once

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

// The x-interval [x_begin, x_end] filled with the chart's shade colour behind the data (e.g. flagged
// frames). x_begin <= x_end; parts outside the x range are clipped.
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
  // nice ticks, and by one more tick where a horizontal line would fall on the frame. Give both or
  // neither; y_min < y_max.
  double y_min = std::numeric_limits<double>::quiet_NaN();
  double y_max = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> y_include;  // values the automatic range covers (e.g. 0 for errors); default none
  double min_y_span = 0.0;        // smallest automatic span (>= 0; e.g. so that a locked angle stays flat)
};

struct LineChart {
  std::string title;               // centred at the top; empty = no title row
  std::string x_label;             // below every panel of the bottom row
  std::vector<ChartPanel> panels;  // at least one; filled row by row
  int columns = 1;                 // panels per row, >= 1
  // Legend text of the shaded ranges (a grey swatch in the legend); empty = not in the legend.
  std::string shaded_label;
  // The x range shared by every panel; NaN (default) = the finite data's x range, exactly (not widened:
  // a time axis starts at the first frame). Give both or neither; x_min < x_max.
  double x_min = std::numeric_limits<double>::quiet_NaN();
  double x_max = std::numeric_limits<double>::quiet_NaN();
};

struct ChartOptions {
  int width = 1200;         // picture width, pixels (>= 200)
  int panel_height = 300;   // height of one grid cell, pixels (>= 100)
  int max_ticks = 8;        // at most this many ticks per axis (>= 2); steps are 1, 2 or 5 x 10^k
  double font_scale = 0.5;  // OpenCV Hershey simplex scale of tick labels; titles 1.4x (> 0)
  Bgr8 background = Bgr8::FromRgb(255, 255, 255);
  Bgr8 axis_colour = Bgr8::FromRgb(0, 0, 0);         // plot frame, ticks, text
  Bgr8 grid_colour = Bgr8::FromRgb(225, 225, 225);   // grid lines at the ticks
  Bgr8 shade_colour = Bgr8::FromRgb(215, 215, 215);  // shaded ranges
  bool grid = true;
  int dash_length = 10;  // pixels along the line, drawn then skipped (dashed series and lines)
  int dash_gap = 7;
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

// Nice ticks: the multiples of step = {1, 2, 5} x 10^k inside [lo, hi] (to within 1e-9 steps),
// with the smallest such step that gives at most `max_ticks` of them. Needs finite lo < hi and
// max_ticks >= 2 (LEGTRACK_CHECK). Example: (0, 1.37, 8) -> step 0.2: 0, 0.2, ..., 1.2.
std::vector<double> NiceTicks(double lo, double hi, int max_ticks);
// The step NiceTicks uses.
double NiceTickStep(double lo, double hi, int max_ticks);
// A tick value as text with as many decimals as `step` needs ("0.25" for step 0.05, "20" for 10;
// never "-0").
std::string FormatChartTick(double value, double step);

// Where a panel sits in the picture and how its values map to pixels.
struct ChartPanelLayout {
  // The plot area's pixel bounds (the frame is drawn on these lines; data is clipped to them).
  int plot_left = 0, plot_top = 0, plot_right = 0, plot_bottom = 0;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  // the axis ranges
  std::vector<double> x_ticks, y_ticks;
  // Linear maps: x_min -> plot_left, x_max -> plot_right, y_min -> plot_bottom, y_max -> plot_top
  // (sub-pixel, pixel-centre convention).
  double XToPixel(double x) const;
  double YToPixel(double y) const;
};

struct ChartLayout {
  int width = 0, height = 0;              // the picture
  int legend_top = 0, legend_height = 0;  // the legend strip (height 0: no legend entry)
  std::vector<ChartPanelLayout> panels;   // one per chart panel, same order
};

// The layout of `chart`. InputError naming the chart (its title), the panel and the series for a bad
// spec: no panel, columns < 1, x and y of different lengths, only one of x_min/x_max (y_min/y_max)
// given or min >= max, a non-finite explicit range, x_begin > x_end, thickness < 1; and bad options.
ChartLayout LayOutChart(const LineChart& chart, const ChartOptions& options = {});

// Palette for series (Tableau 10): index modulo 10.
Bgr8 ChartColour(int index);

// The picture of `chart`: LayOutChart's size, the background, per panel the shaded ranges, the grid,
// the horizontal lines, the series (antialiased, clipped to the plot area), the frame, ticks and
// labels; the title and the legend (one entry per distinct series label, in first-seen order, then
// the shaded ranges' label). 3 channels (BGR). InputError as LayOutChart.
ImageU8 DrawLineChart(const LineChart& chart, const ChartOptions& options = {});

// DrawLineChart encoded as a PNG file's bytes (to write with core/atomic_file.h among other outputs).
std::string LineChartPng(const LineChart& chart, const ChartOptions& options = {});

// ---- Legends of other pictures (the model tool's poses) ------------------------------------------

// One legend entry: a filled swatch of `colour` and its label, or the label alone (a note on how the
// picture is laid out, e.g. which row is which view).
struct LegendItem {
  std::string label;
  Bgr8 colour = Bgr8::FromRgb(0, 0, 0);
  bool swatch = true;
};

struct LegendStripOptions {
  double font_scale = 0.5;  // OpenCV Hershey simplex scale of the labels (> 0)
  Bgr8 background = Bgr8::FromRgb(255, 255, 255);
  Bgr8 text_colour = Bgr8::FromRgb(0, 0, 0);
  // Throws InputError naming the field when a value is out of range.
  void Validate() const;
};

// A legend strip: the items left to right in rows, each kept whole (a row breaks between items; a
// note after a swatch item stands further off), with a margin around. Its width is `width`, or the widest item and the margins when that is wider (a
// caller stacking it under a narrower picture widens the picture: nothing is cut off); its height
// fits its rows. 3 channels (BGR). No item: a 0 x 0 image. InputError for width < 1 or bad options.
ImageU8 DrawLegendStrip(const std::vector<LegendItem>& items, int width, const LegendStripOptions& options = {});

}  // namespace legtrack
