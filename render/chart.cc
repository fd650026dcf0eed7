#include "render/chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/csv.h"
#include "core/cv_view.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kShift = 4;  // sub-pixel bits of cv::line coordinates
constexpr double kSubPixel = 1 << kShift;
constexpr double kTitleScale = 1.4;  // chart title, relative to options.font_scale
constexpr double kPanelTitleScale = 1.15;
constexpr int kTickLength = 5;

struct TextSize {
  int width = 0, height = 0, baseline = 0;
};

TextSize Measure(const std::string& text, double scale, int thickness = 1) {
  if (text.empty()) return {};
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  return {size.width, size.height, baseline};
}

cv::Scalar Bgr(const Bgr8& c) { return cv::Scalar(c.b, c.g, c.r); }

std::string ChartName(const LineChart& chart) { return "chart '" + chart.title + "'"; }
std::string PanelName(const LineChart& chart, size_t p) {
  return ChartName(chart) + ", panel " + std::to_string(p + 1) + " '" + chart.panels[p].title + "'";
}

void CheckRange(double lo, double hi, const std::string& where, const char* lo_name, const char* hi_name) {
  const bool has_lo = !std::isnan(lo), has_hi = !std::isnan(hi);
  if (has_lo != has_hi) {
    ThrowInputError(where, std::string("only one of ") + lo_name + " and " + hi_name + " is given",
                    "Give both (a fixed range) or neither (from the data)");
  }
  if (!has_lo) return;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi)) {
    ThrowInputError(where, std::string(lo_name) + " = " + FormatDouble(lo) + ", " + hi_name + " = " +
                               FormatDouble(hi) + ": expected finite values with " + lo_name + " < " + hi_name);
  }
}

void ValidateChart(const LineChart& chart) {
  if (chart.panels.empty()) ThrowInputError(ChartName(chart), "no panel", "Add at least one ChartPanel");
  if (chart.columns < 1) {
    ThrowInputError(ChartName(chart), "columns = " + std::to_string(chart.columns) + ", expected >= 1");
  }
  CheckRange(chart.x_min, chart.x_max, ChartName(chart), "x_min", "x_max");
  for (size_t p = 0; p < chart.panels.size(); ++p) {
    const ChartPanel& panel = chart.panels[p];
    CheckRange(panel.y_min, panel.y_max, PanelName(chart, p), "y_min", "y_max");
    if (!(panel.min_y_span >= 0) || !std::isfinite(panel.min_y_span)) {
      ThrowInputError(PanelName(chart, p), "min_y_span " + FormatDouble(panel.min_y_span) + ", expected >= 0");
    }
    for (const double v : panel.y_include) {
      if (!std::isfinite(v)) ThrowInputError(PanelName(chart, p), "a y_include value is not finite");
    }
    for (const ChartSeries& s : panel.series) {
      const std::string where = PanelName(chart, p) + ", series '" + s.label + "'";
      if (s.x.size() != s.y.size()) {
        ThrowInputError(where, "x has " + std::to_string(s.x.size()) + " values and y " + std::to_string(s.y.size()),
                        "Give x and y of the same length (NaN for a missing value)");
      }
      if (s.thickness < 1) ThrowInputError(where, "thickness " + std::to_string(s.thickness) + ", expected >= 1");
    }
    for (const ChartHorizontalLine& h : panel.horizontal_lines) {
      if (!std::isfinite(h.y)) {
        ThrowInputError(PanelName(chart, p) + ", horizontal line '" + h.label + "'", "y is not finite");
      }
      if (h.thickness < 1) {
        ThrowInputError(PanelName(chart, p) + ", horizontal line '" + h.label + "'",
                        "thickness " + std::to_string(h.thickness) + ", expected >= 1");
      }
    }
    for (const ChartShadedRange& r : panel.shaded) {
      if (!std::isfinite(r.x_begin) || !std::isfinite(r.x_end) || r.x_begin > r.x_end) {
        std::ostringstream problem;
        problem << "[" << FormatDouble(r.x_begin) << ", " << FormatDouble(r.x_end)
                << "]: expected finite x_begin <= x_end";
        ThrowInputError(PanelName(chart, p) + ", shaded range", problem.str());
      }
    }
  }
}

// Auto range of finite values; [0, 1] without any; a single value widened by 1 (or 10% of it).
void WidenDegenerate(double* lo, double* hi) {
  if (*lo > *hi) {
    *lo = 0.0;
    *hi = 1.0;
  } else if (*hi - *lo <= 1e-12 * std::max(1.0, std::abs(*lo))) {
    const double half = *lo == 0.0 ? 1.0 : 0.1 * std::abs(*lo);
    *lo -= half;
    *hi += half;
  }
}

struct LegendEntry {
  std::string label;
  Bgr8 colour;
  bool dashed = false;
  bool shade = false;
  int thickness = 2;
  int x = 0, y = 0;  // top-left of the entry (swatch), set by PlaceLegend
};

constexpr int kSwatchWidth = 30;

// Legend entries placed in rows below `top`; returns the strip's height (0 without entries).
int PlaceLegend(const LineChart& chart, const ChartOptions& options, int top, std::vector<LegendEntry>* entries) {
  entries->clear();
  bool any_shade = false;
  for (const ChartPanel& panel : chart.panels) {
    any_shade = any_shade || !panel.shaded.empty();
    for (const ChartSeries& s : panel.series) {
      if (s.label.empty()) continue;
      if (std::any_of(entries->begin(), entries->end(), [&](const LegendEntry& e) { return e.label == s.label; }))
        continue;
      LegendEntry e;
      e.label = s.label;
      e.colour = s.colour;
      e.dashed = s.dashed;
      e.thickness = s.thickness;
      entries->push_back(e);
    }
  }
  if (any_shade && !chart.shaded_label.empty()) {
    LegendEntry e;
    e.label = chart.shaded_label;
    e.colour = options.shade_colour;
    e.shade = true;
    entries->push_back(e);
  }
  if (entries->empty()) return 0;
  const int row_height = Measure("Ag", options.font_scale).height + 14;
  int x = 12, y = top + 4;
  for (LegendEntry& e : *entries) {
    const int w = kSwatchWidth + 6 + Measure(e.label, options.font_scale).width + 22;
    if (x > 12 && x + w > options.width - 12) {
      x = 12;
      y += row_height;
    }
    e.x = x;
    e.y = y;
    x += w;
  }
  return y + row_height - top;
}

int HeaderHeight(const LineChart& chart, const ChartOptions& options) {
  return chart.title.empty() ? 6 : Measure(chart.title, kTitleScale * options.font_scale, 2).height + 20;
}

}  // namespace

void ChartOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("ChartOptions." + field + " = " + value, rule);
  };
  if (width < 200) fail("width", std::to_string(width), "expected >= 200 px");
  if (panel_height < 100) fail("panel_height", std::to_string(panel_height), "expected >= 100 px");
  if (max_ticks < 2) fail("max_ticks", std::to_string(max_ticks), "expected >= 2");
  if (!(font_scale > 0) || !std::isfinite(font_scale)) fail("font_scale", FormatDouble(font_scale), "expected > 0");
  if (dash_length < 1) fail("dash_length", std::to_string(dash_length), "expected >= 1 px");
  if (dash_gap < 1) fail("dash_gap", std::to_string(dash_gap), "expected >= 1 px");
}

double NiceTickStep(double lo, double hi, int max_ticks) {
  LEGTRACK_CHECK(std::isfinite(lo) && std::isfinite(hi) && lo < hi && max_ticks >= 2)
      << "NiceTickStep(" << lo << ", " << hi << ", " << max_ticks << ")";
  const double span = hi - lo;
  // Start one decade below the span / max_ticks and take the first 1-2-5 step that fits.
  double decade = std::pow(10.0, std::floor(std::log10(span / max_ticks)) - 1);
  for (;;) {
    for (const double m : {1.0, 2.0, 5.0}) {
      const double step = m * decade;
      const double first = std::ceil(lo / step - 1e-9), last = std::floor(hi / step + 1e-9);
      if (last - first + 1 <= max_ticks) return step;
    }
    decade *= 10;
  }
}

std::vector<double> NiceTicks(double lo, double hi, int max_ticks) {
  const double step = NiceTickStep(lo, hi, max_ticks);
  std::vector<double> ticks;
  const long long first = static_cast<long long>(std::ceil(lo / step - 1e-9));
  const long long last = static_cast<long long>(std::floor(hi / step + 1e-9));
  for (long long k = first; k <= last; ++k) ticks.push_back(static_cast<double>(k) * step);
  return ticks;
}

std::string FormatChartTick(double value, double step) {
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  if (std::abs(value) < 0.5 * step) value = 0.0;  // no "-0"
  return FormatFixed(value, decimals);
}

double ChartPanelLayout::XToPixel(double x) const {
  return plot_left + (x - x_min) / (x_max - x_min) * (plot_right - plot_left);
}
double ChartPanelLayout::YToPixel(double y) const {
  return plot_bottom - (y - y_min) / (y_max - y_min) * (plot_bottom - plot_top);
}

Bgr8 ChartColour(int index) {
  static const Bgr8 palette[10] = {
      Bgr8::FromRgb(31, 119, 180), Bgr8::FromRgb(214, 39, 40),   Bgr8::FromRgb(44, 160, 44),
      Bgr8::FromRgb(255, 127, 14), Bgr8::FromRgb(148, 103, 189), Bgr8::FromRgb(140, 86, 75),
      Bgr8::FromRgb(227, 119, 194), Bgr8::FromRgb(127, 127, 127), Bgr8::FromRgb(188, 189, 34),
      Bgr8::FromRgb(23, 190, 207)};
  return palette[((index % 10) + 10) % 10];
}

ChartLayout LayOutChart(const LineChart& chart, const ChartOptions& options) {
  options.Validate();
  ValidateChart(chart);
  ChartLayout layout;
  layout.width = options.width;
  // The shared x range.
  double x_min = chart.x_min, x_max = chart.x_max;
  if (std::isnan(x_min)) {
    x_min = std::numeric_limits<double>::infinity();
    x_max = -x_min;
    for (const ChartPanel& panel : chart.panels) {
      for (const ChartSeries& s : panel.series) {
        for (size_t i = 0; i < s.x.size(); ++i) {
          if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
          x_min = std::min(x_min, s.x[i]);
          x_max = std::max(x_max, s.x[i]);
        }
      }
      for (const ChartShadedRange& r : panel.shaded) {
        x_min = std::min(x_min, r.x_begin);
        x_max = std::max(x_max, r.x_end);
      }
    }
    WidenDegenerate(&x_min, &x_max);
  }
  const std::vector<double> x_ticks = NiceTicks(x_min, x_max, options.max_ticks);
  const double x_step = NiceTickStep(x_min, x_max, options.max_ticks);

  const int header = HeaderHeight(chart, options);
  std::vector<LegendEntry> legend;
  layout.legend_top = header;
  layout.legend_height = PlaceLegend(chart, options, header, &legend);
  const int grid_top = header + layout.legend_height;
  const int rows = static_cast<int>((chart.panels.size() + chart.columns - 1) / chart.columns);
  layout.height = grid_top + rows * options.panel_height + 4;

  const TextSize tick_text = Measure("0123456789", options.font_scale);
  const int panel_title_height = Measure("Ag", kPanelTitleScale * options.font_scale).height;
  const int label_height = Measure("Ag", options.font_scale).height;
  int last_x_label_half = 0;
  if (!x_ticks.empty())
    last_x_label_half = Measure(FormatChartTick(x_ticks.back(), x_step), options.font_scale).width / 2;
  // First the y ranges and the widest tick label per panel; panels of one column share the widest
  // left margin so that their plot areas line up.
  std::vector<int> tick_label_width(chart.panels.size(), 0);
  std::vector<int> column_margin(chart.columns, 0);
  for (size_t p = 0; p < chart.panels.size(); ++p) {
    const ChartPanel& panel = chart.panels[p];
    ChartPanelLayout pl;
    pl.x_min = x_min;
    pl.x_max = x_max;
    pl.x_ticks = x_ticks;
    // The y range: the finite values and the horizontal lines, widened to nice ticks.
    if (!std::isnan(panel.y_min)) {
      pl.y_min = panel.y_min;
      pl.y_max = panel.y_max;
    } else {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const ChartSeries& s : panel.series) {
        for (size_t i = 0; i < s.y.size(); ++i) {
          if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
          lo = std::min(lo, s.y[i]);
          hi = std::max(hi, s.y[i]);
        }
      }
      for (const ChartHorizontalLine& h : panel.horizontal_lines) {
        lo = std::min(lo, h.y);
        hi = std::max(hi, h.y);
      }
      for (const double v : panel.y_include) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      if (lo <= hi && hi - lo < panel.min_y_span) {
        const double middle = 0.5 * (lo + hi);
        lo = middle - 0.5 * panel.min_y_span;
        hi = middle + 0.5 * panel.min_y_span;
      }
      WidenDegenerate(&lo, &hi);
      // Widening can add ticks: settle in a few rounds.
      bool lines_clear = false;
      for (int round = 0; round < 6; ++round) {
        const double step = NiceTickStep(lo, hi, options.max_ticks);
        double wide_lo = std::floor(lo / step + 1e-9) * step, wide_hi = std::ceil(hi / step - 1e-9) * step;
        if (!lines_clear && wide_lo == lo && wide_hi == hi) {
          // A horizontal line on the frame would hide in it: one more tick on that side.
          lines_clear = true;
          for (const ChartHorizontalLine& h : panel.horizontal_lines) {
            if (std::abs(h.y - wide_hi) < 1e-9 * step) wide_hi += step;
            if (std::abs(h.y - wide_lo) < 1e-9 * step &&
                !std::count(panel.y_include.begin(), panel.y_include.end(), h.y))
              wide_lo -= step;
          }
        }
        if (wide_lo == lo && wide_hi == hi) break;
        lo = wide_lo;
        hi = wide_hi;
      }
      pl.y_min = lo;
      pl.y_max = hi;
    }
    pl.y_ticks = NiceTicks(pl.y_min, pl.y_max, options.max_ticks);
    const double y_step = NiceTickStep(pl.y_min, pl.y_max, options.max_ticks);
    for (const double t : pl.y_ticks) {
      tick_label_width[p] =
          std::max(tick_label_width[p], Measure(FormatChartTick(t, y_step), options.font_scale).width);
    }
    const int column = static_cast<int>(p) % chart.columns;
    column_margin[column] = std::max(
        column_margin[column], (panel.y_label.empty() ? 0 : label_height + 12) + tick_label_width[p] + kTickLength + 6);
    layout.panels.push_back(pl);
  }
  for (size_t p = 0; p < chart.panels.size(); ++p) {
    ChartPanelLayout& pl = layout.panels[p];
    const int column = static_cast<int>(p) % chart.columns, row = static_cast<int>(p) / chart.columns;
    const int cell_left = column * options.width / chart.columns;
    const int cell_right = (column + 1) * options.width / chart.columns;
    const int cell_top = grid_top + row * options.panel_height;
    pl.plot_left = cell_left + 8 + column_margin[column];
    pl.plot_right = cell_right - std::max(16, last_x_label_half + 6);
    pl.plot_top = cell_top + panel_title_height + 16;
    pl.plot_bottom = cell_top + options.panel_height - (kTickLength + 8 + tick_text.height + 8) -
                     (chart.x_label.empty() ? 0 : label_height + 10);
    if (pl.plot_right - pl.plot_left < 40 || pl.plot_bottom - pl.plot_top < 30) {
      ThrowInputError(PanelName(chart, p),
                      "the plot area is " + std::to_string(pl.plot_right - pl.plot_left) + " x " +
                          std::to_string(pl.plot_bottom - pl.plot_top) + " px, too small to draw",
                      "Increase ChartOptions::width or panel_height, or use fewer columns");
    }
  }
  return layout;
}

namespace {

// Draws the polyline through `points` (pixels, relative to `image`), solid or dashed; the dash
// pattern runs on along the whole polyline.
void DrawPolyline(cv::Mat& image, const std::vector<cv::Point2d>& points, const cv::Scalar& colour, int thickness,
                  bool dashed, const ChartOptions& options, double* phase) {
  auto segment = [&](const cv::Point2d& a, const cv::Point2d& b) {
    cv::line(image,
             cv::Point(static_cast<int>(std::lround(a.x * kSubPixel)), static_cast<int>(std::lround(a.y * kSubPixel))),
             cv::Point(static_cast<int>(std::lround(b.x * kSubPixel)), static_cast<int>(std::lround(b.y * kSubPixel))),
             colour, thickness, cv::LINE_AA, kShift);
  };
  if (points.size() == 1 && !dashed) {
    segment(points[0], points[0]);  // a lone value: a dot
    return;
  }
  const double period = options.dash_length + options.dash_gap;
  for (size_t i = 1; i < points.size(); ++i) {
    const cv::Point2d a = points[i - 1], b = points[i];
    if (!dashed) {
      segment(a, b);
      continue;
    }
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    double s = 0.0;
    while (s < length) {
      const double in_period = std::fmod(*phase, period);
      const bool on = in_period < options.dash_length;
      const double run = std::min(length - s, (on ? options.dash_length : period) - in_period);
      if (on) {
        const cv::Point2d p = a + (b - a) * (s / length), q = a + (b - a) * ((s + run) / length);
        segment(p, q);
      }
      s += run;
      *phase += run;
    }
  }
}

void PutText(cv::Mat& image, const std::string& text, cv::Point bottom_left, double scale, const Bgr8& colour,
             int thickness = 1) {
  if (!text.empty()) cv::putText(image, text, bottom_left, kFont, scale, Bgr(colour), thickness, cv::LINE_AA);
}

// Text turned 90 degrees counter-clockwise (reading upwards), centred at (centre_x, centre_y).
void PutVerticalText(cv::Mat& image, const std::string& text, int centre_x, int centre_y, double scale,
                     const ChartOptions& options) {
  if (text.empty()) return;
  const TextSize size = Measure(text, scale);
  cv::Mat strip(size.height + size.baseline + 2, size.width + 2, CV_8UC3, Bgr(options.background));
  PutText(strip, text, cv::Point(1, size.height + 1), scale, options.axis_colour);
  cv::Mat turned;
  cv::rotate(strip, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect target(centre_x - turned.cols / 2, centre_y - turned.rows / 2, turned.cols, turned.rows);
  const cv::Rect inside = target & cv::Rect(0, 0, image.cols, image.rows);
  if (inside.area() == 0) return;
  turned(cv::Rect(inside.x - target.x, inside.y - target.y, inside.width, inside.height)).copyTo(image(inside));
}

}  // namespace

namespace {

cv::Mat DrawChartBgr(const LineChart& chart, const ChartOptions& options) {
  const ChartLayout layout = LayOutChart(chart, options);
  cv::Mat image(layout.height, layout.width, CV_8UC3, Bgr(options.background));
  const double s = options.font_scale;
  const TextSize tick_text = Measure("0123456789", s);

  for (size_t p = 0; p < chart.panels.size(); ++p) {
    const ChartPanel& panel = chart.panels[p];
    const ChartPanelLayout& pl = layout.panels[p];
    const cv::Rect plot_rect(pl.plot_left, pl.plot_top, pl.plot_right - pl.plot_left + 1,
                             pl.plot_bottom - pl.plot_top + 1);
    cv::Mat plot = image(plot_rect);  // drawing here clips to the plot area
    const cv::Point2d origin(pl.plot_left, pl.plot_top);
    // Shaded ranges, whole pixels whose centre lies inside [x_begin, x_end] (at least one pixel wide).
    for (const ChartShadedRange& r : panel.shaded) {
      const double a = pl.XToPixel(r.x_begin) - origin.x, b = pl.XToPixel(r.x_end) - origin.x;
      int x0 = static_cast<int>(std::ceil(a - 1e-9)), x1 = static_cast<int>(std::floor(b + 1e-9));
      if (x1 < x0) x0 = x1 = static_cast<int>(std::lround(0.5 * (a + b)));
      x0 = std::max(x0, 0);
      x1 = std::min(x1, plot.cols - 1);
      if (x1 >= x0) plot(cv::Rect(x0, 0, x1 - x0 + 1, plot.rows)).setTo(Bgr(options.shade_colour));
    }
    if (options.grid) {
      for (const double t : pl.x_ticks) {
        const int x = static_cast<int>(std::lround(pl.XToPixel(t) - origin.x));
        cv::line(plot, cv::Point(x, 0), cv::Point(x, plot.rows - 1), Bgr(options.grid_colour), 1);
      }
      for (const double t : pl.y_ticks) {
        const int y = static_cast<int>(std::lround(pl.YToPixel(t) - origin.y));
        cv::line(plot, cv::Point(0, y), cv::Point(plot.cols - 1, y), Bgr(options.grid_colour), 1);
      }
    }
    for (const ChartHorizontalLine& h : panel.horizontal_lines) {
      const double y = pl.YToPixel(h.y) - origin.y;
      double phase = 0.0;
      DrawPolyline(plot, {{0.0, y}, {static_cast<double>(plot.cols - 1), y}}, Bgr(h.colour), h.thickness, h.dashed,
                   options, &phase);
      if (!h.label.empty()) {
        const TextSize size = Measure(h.label, s);
        PutText(plot, h.label,
                cv::Point(plot.cols - size.width - 6, static_cast<int>(std::lround(y)) - h.thickness - 4), s, h.colour);
      }
    }
    for (const ChartSeries& series : panel.series) {
      double phase = 0.0;
      std::vector<cv::Point2d> run;
      auto flush = [&] {
        if (!run.empty()) DrawPolyline(plot, run, Bgr(series.colour), series.thickness, series.dashed, options, &phase);
        run.clear();
      };
      for (size_t i = 0; i < series.x.size(); ++i) {
        if (!std::isfinite(series.x[i]) || !std::isfinite(series.y[i])) {
          flush();
          continue;
        }
        run.emplace_back(pl.XToPixel(series.x[i]) - origin.x, pl.YToPixel(series.y[i]) - origin.y);
      }
      flush();
    }
    // Frame, ticks, tick labels.
    cv::rectangle(image, cv::Point(pl.plot_left, pl.plot_top), cv::Point(pl.plot_right, pl.plot_bottom),
                  Bgr(options.axis_colour), 1);
    const double x_step = NiceTickStep(pl.x_min, pl.x_max, options.max_ticks);
    for (const double t : pl.x_ticks) {
      const int x = static_cast<int>(std::lround(pl.XToPixel(t)));
      cv::line(image, cv::Point(x, pl.plot_bottom), cv::Point(x, pl.plot_bottom + kTickLength),
               Bgr(options.axis_colour), 1);
      const std::string text = FormatChartTick(t, x_step);
      const TextSize size = Measure(text, s);
      PutText(image, text, cv::Point(x - size.width / 2, pl.plot_bottom + kTickLength + 6 + tick_text.height), s,
              options.axis_colour);
    }
    const double y_step = NiceTickStep(pl.y_min, pl.y_max, options.max_ticks);
    int widest = 0;
    for (const double t : pl.y_ticks) {
      const int y = static_cast<int>(std::lround(pl.YToPixel(t)));
      cv::line(image, cv::Point(pl.plot_left - kTickLength, y), cv::Point(pl.plot_left, y), Bgr(options.axis_colour),
               1);
      const std::string text = FormatChartTick(t, y_step);
      const TextSize size = Measure(text, s);
      widest = std::max(widest, size.width);
      PutText(image, text, cv::Point(pl.plot_left - kTickLength - 4 - size.width, y + size.height / 2), s,
              options.axis_colour);
    }
    // Titles and axis labels.
    PutText(image, panel.title, cv::Point(pl.plot_left, pl.plot_top - 8), kPanelTitleScale * s, options.axis_colour);
    if (!panel.y_label.empty()) {
      const int label_height = Measure("Ag", s).height;
      const int cell_left = static_cast<int>(p) % chart.columns * options.width / chart.columns;
      PutVerticalText(
          image, panel.y_label,
          std::min(cell_left + 10 + label_height / 2, pl.plot_left - kTickLength - 10 - widest - label_height / 2),
          (pl.plot_top + pl.plot_bottom) / 2, s, options);
    }
    if (!chart.x_label.empty()) {
      const TextSize size = Measure(chart.x_label, s);
      PutText(image, chart.x_label,
              cv::Point((pl.plot_left + pl.plot_right - size.width) / 2,
                        pl.plot_bottom + kTickLength + 8 + tick_text.height + 8 + size.height),
              s, options.axis_colour);
    }
  }
  // Chart title and legend.
  if (!chart.title.empty()) {
    const TextSize size = Measure(chart.title, kTitleScale * s, 2);
    PutText(image, chart.title, cv::Point((layout.width - size.width) / 2, 10 + size.height), kTitleScale * s,
            options.axis_colour, 2);
  }
  std::vector<LegendEntry> legend;
  PlaceLegend(chart, options, layout.legend_top, &legend);
  const int text_height = Measure("Ag", s).height;
  for (const LegendEntry& e : legend) {
    const int mid = e.y + (text_height + 10) / 2;
    if (e.shade) {
      cv::rectangle(image, cv::Point(e.x, mid - 6), cv::Point(e.x + kSwatchWidth, mid + 6), Bgr(e.colour), cv::FILLED);
    } else {
      double phase = 0.0;
      ChartOptions swatch = options;
      swatch.dash_length = 6;
      swatch.dash_gap = 4;
      DrawPolyline(image,
                   {{static_cast<double>(e.x), static_cast<double>(mid)},
                    {static_cast<double>(e.x + kSwatchWidth), static_cast<double>(mid)}},
                   Bgr(e.colour), e.thickness, e.dashed, swatch, &phase);
    }
    PutText(image, e.label, cv::Point(e.x + kSwatchWidth + 6, mid + text_height / 2), s, options.axis_colour);
  }
  return image;
}

}  // namespace

ImageU8 DrawLineChart(const LineChart& chart, const ChartOptions& options) {
  const cv::Mat drawn = DrawChartBgr(chart, options);
  LEGTRACK_CHECK(drawn.type() == CV_8UC3) << "chart drawing type " << drawn.type();
  ImageU8 image(drawn.cols, drawn.rows, 3);
  cv::Mat header = CvView(image);
  drawn.copyTo(header);  // same size and type: copies into image.data
  return image;
}

std::string LineChartPng(const LineChart& chart, const ChartOptions& options) {
  return EncodePng(DrawLineChart(chart, options), {.compression = 6}, ChartName(chart));
}

void LegendStripOptions::Validate() const {
  if (!(font_scale > 0) || !std::isfinite(font_scale)) {
    ThrowInputError("LegendStripOptions.font_scale = " + FormatDouble(font_scale), "expected a finite number > 0");
  }
}

ImageU8 DrawLegendStrip(const std::vector<LegendItem>& items, int width, const LegendStripOptions& options) {
  options.Validate();
  if (width < 1) ThrowInputError("legend width", "= " + std::to_string(width) + ", expected >= 1");
  if (items.empty()) return ImageU8();
  const double scale = options.font_scale;
  const int thickness = scale >= 1.0 ? 2 : 1;
  const TextSize ag = Measure("Ag", scale, thickness);
  const int text_height = ag.height + ag.baseline;
  const int pad = std::max(3, text_height / 3);      // margin around, and between rows
  const int swatch = std::max(6, ag.height);          // square side
  const int gap = std::max(4, text_height / 3);       // swatch to label
  const int spacing = std::max(8, 2 * text_height / 3);  // between items
  std::vector<int> item_width;
  int widest = 0;
  for (const LegendItem& item : items) {
    const int w = (item.swatch ? swatch + gap : 0) + Measure(item.label, scale, thickness).width;
    item_width.push_back(w);
    widest = std::max(widest, w);
  }
  const int strip_width = std::max(width, widest + 2 * pad);
  // Rows: place items while they fit (each row starts with an item even if only it fits).
  std::vector<std::pair<int, int>> at;  // x, row per item
  int x = pad, row = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    // A note after a swatch stands further off, so it does not read as that swatch's label.
    if (i > 0 && !items[i].swatch && items[i - 1].swatch) x += 2 * spacing;
    if (x > pad && x + item_width[i] > strip_width - pad) {
      x = pad;
      ++row;
    }
    at.emplace_back(x, row);
    x += item_width[i] + spacing;
  }
  const int row_height = text_height + pad;
  const int height = pad + (row + 1) * row_height;
  cv::Mat image(height, strip_width, CV_8UC3, Bgr(options.background));
  for (size_t i = 0; i < items.size(); ++i) {
    const int top = pad + at[i].second * row_height;
    int left = at[i].first;
    if (items[i].swatch) {
      const int y0 = top + (ag.height - swatch) / 2;
      cv::rectangle(image, cv::Point(left, y0), cv::Point(left + swatch - 1, y0 + swatch - 1), Bgr(items[i].colour),
                    cv::FILLED);
      left += swatch + gap;
    }
    PutText(image, items[i].label, cv::Point(left, top + ag.height), scale, options.text_colour, thickness);
  }
  ImageU8 out(strip_width, height, 3);
  cv::Mat view = CvView(out);
  image.copyTo(view);
  return out;
}

}  // namespace legtrack
