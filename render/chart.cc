#include "render/chart.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {
namespace {

constexpr const char* kFormat = "legtrack-line-chart 1";
constexpr int kMinCellWidth = 100;  // pixels per column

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

void ValidateGeometry(const LineChart& chart) {
  if (chart.panels.empty()) ThrowInputError(ChartName(chart), "no panel", "Add at least one ChartPanel");
  if (chart.width < 200) {
    ThrowInputError(ChartName(chart), "width = " + std::to_string(chart.width) + " px, expected >= 200");
  }
  if (chart.panel_height < 100) {
    ThrowInputError(ChartName(chart), "panel_height = " + std::to_string(chart.panel_height) + " px, expected >= 100");
  }
  if (chart.columns < 1) {
    ThrowInputError(ChartName(chart), "columns = " + std::to_string(chart.columns) + ", expected >= 1");
  }
  if (chart.width / chart.columns < kMinCellWidth) {
    ThrowInputError(ChartName(chart),
                    CountOf(chart.columns, "column") + " in " + std::to_string(chart.width) +
                        " px leave each panel too small to draw (< " + std::to_string(kMinCellWidth) + " px)",
                    "Increase the width, or use fewer columns");
  }
  CheckRange(chart.x_min, chart.x_max, ChartName(chart), "x_min", "x_max");
}

void ValidatePanel(const LineChart& chart, size_t p) {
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
    const std::string where = PanelName(chart, p) + ", horizontal line '" + h.label + "'";
    if (!std::isfinite(h.y)) ThrowInputError(where, "y is not finite");
    if (h.thickness < 1) ThrowInputError(where, "thickness " + std::to_string(h.thickness) + ", expected >= 1");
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

// ---- Writing --------------------------------------------------------------------------------------

// A number as YAML reads it back: shortest round trip, .nan / .inf / -.inf.
std::string SpecNumber(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  return FormatDouble(value);
}

void EmitNumbers(YAML::Emitter& y, const std::vector<double>& values) {
  y << YAML::Flow << YAML::BeginSeq;
  for (const double v : values) y << SpecNumber(v);
  y << YAML::EndSeq;
}

std::string HexColour(const Bgr8& c) {
  char text[8];
  std::snprintf(text, sizeof(text), "#%02x%02x%02x", c.r, c.g, c.b);
  return text;
}

void EmitLine(YAML::Emitter& y, const Bgr8& colour, bool dashed, int thickness) {
  y << YAML::Key << "colour" << YAML::Value << YAML::DoubleQuoted << HexColour(colour);
  y << YAML::Key << "dashed" << YAML::Value << dashed;
  y << YAML::Key << "thickness" << YAML::Value << thickness;
}

void EmitPanel(YAML::Emitter& y, const ChartPanel& panel) {
  y << YAML::BeginMap;
  y << YAML::Key << "title" << YAML::Value << YAML::DoubleQuoted << panel.title;
  y << YAML::Key << "y_label" << YAML::Value << YAML::DoubleQuoted << panel.y_label;
  if (!std::isnan(panel.y_min)) {
    y << YAML::Key << "y_min" << YAML::Value << SpecNumber(panel.y_min);
    y << YAML::Key << "y_max" << YAML::Value << SpecNumber(panel.y_max);
  }
  y << YAML::Key << "y_include" << YAML::Value;
  EmitNumbers(y, panel.y_include);
  y << YAML::Key << "min_y_span" << YAML::Value << SpecNumber(panel.min_y_span);
  y << YAML::Key << "shaded" << YAML::Value << YAML::BeginSeq;
  for (const ChartShadedRange& r : panel.shaded) EmitNumbers(y, {r.x_begin, r.x_end});
  y << YAML::EndSeq;
  y << YAML::Key << "horizontal_lines" << YAML::Value << YAML::BeginSeq;
  for (const ChartHorizontalLine& h : panel.horizontal_lines) {
    y << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "y" << YAML::Value << SpecNumber(h.y);
    y << YAML::Key << "label" << YAML::Value << YAML::DoubleQuoted << h.label;
    EmitLine(y, h.colour, h.dashed, h.thickness);
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;
  y << YAML::Key << "series" << YAML::Value << YAML::BeginSeq;
  for (const ChartSeries& s : panel.series) {
    y << YAML::BeginMap;
    y << YAML::Key << "label" << YAML::Value << YAML::DoubleQuoted << s.label;
    EmitLine(y, s.colour, s.dashed, s.thickness);
    y << YAML::Key << "x" << YAML::Value;
    EmitNumbers(y, s.x);
    y << YAML::Key << "y" << YAML::Value;
    EmitNumbers(y, s.y);
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;
  y << YAML::EndMap;
}

// ---- Reading --------------------------------------------------------------------------------------

bool ParseSpecNumber(const std::string& text, double* value) {
  if (text == ".nan" || text == ".NaN" || text == ".NAN") {
    *value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  for (const char* inf : {".inf", "+.inf", ".Inf", "+.Inf", ".INF", "+.INF"}) {
    if (text == inf) {
      *value = std::numeric_limits<double>::infinity();
      return true;
    }
  }
  for (const char* inf : {"-.inf", "-.Inf", "-.INF"}) {
    if (text == inf) {
      *value = -std::numeric_limits<double>::infinity();
      return true;
    }
  }
  return ParseDouble(text, value);
}

std::vector<double> ReadNumbers(const YamlMap& map, const YAML::Node& node, const std::string& key, int size = -1) {
  if (!node.IsSequence()) map.Fail(key, "expected a list of numbers like [1, 2, .nan]");
  std::vector<double> out;
  for (const auto& item : node) {
    double d = 0;
    if (!item.IsScalar() || !ParseSpecNumber(item.Scalar(), &d)) {
      map.Fail(key, "expected numbers in the list, got '" + (item.IsScalar() ? item.Scalar() : "a nested value") + "'");
    }
    out.push_back(d);
  }
  if (size >= 0 && static_cast<int>(out.size()) != size) {
    map.Fail(key, "expected " + std::to_string(size) + " numbers, found " + std::to_string(out.size()));
  }
  return out;
}

double ReadNumber(const YamlMap& map, const std::string& key, double fallback) {
  if (!map.Has(key)) return fallback;
  const YAML::Node& node = map.node()[key];
  double d = 0;
  if (!node.IsScalar() || !ParseSpecNumber(node.Scalar(), &d)) map.Fail(key, "expected a number");
  return d;
}

Bgr8 ReadColour(const YamlMap& map, const std::string& key, const Bgr8& fallback) {
  if (!map.Has(key)) return fallback;
  const std::string text = map.Get<std::string>(key);
  unsigned r = 0, g = 0, b = 0;
  char end = 0;
  if (text.size() != 7 || std::sscanf(text.c_str(), "#%2x%2x%2x%c", &r, &g, &b, &end) != 3) {
    map.Fail(key, "'" + text + "' is not a colour", "Write colours as \"#rrggbb\" (quoted)");
  }
  return Bgr8::FromRgb(static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g), static_cast<std::uint8_t>(b));
}

ChartPanel ReadPanel(const YamlMap& m) {
  ChartPanel panel;
  panel.title = m.GetOr<std::string>("title", "");
  panel.y_label = m.GetOr<std::string>("y_label", "");
  panel.y_min = ReadNumber(m, "y_min", panel.y_min);
  panel.y_max = ReadNumber(m, "y_max", panel.y_max);
  if (m.Has("y_include")) panel.y_include = ReadNumbers(m, m.node()["y_include"], "y_include");
  panel.min_y_span = ReadNumber(m, "min_y_span", 0.0);
  if (m.Has("shaded")) {
    const YAML::Node shaded = m.node()["shaded"];
    if (!shaded.IsSequence()) m.Fail("shaded", "expected a list of [x_begin, x_end] pairs");
    for (const auto& pair : shaded) {
      const std::vector<double> r = ReadNumbers(m, pair, "shaded", 2);
      panel.shaded.push_back({r[0], r[1]});
    }
  }
  if (m.Has("horizontal_lines")) {
    for (const YamlMap& h : m.MapList("horizontal_lines")) {
      ChartHorizontalLine line;
      line.y = ReadNumber(h, "y", std::numeric_limits<double>::quiet_NaN());
      line.label = h.GetOr<std::string>("label", "");
      line.colour = ReadColour(h, "colour", line.colour);
      line.dashed = h.GetOr<bool>("dashed", line.dashed);
      line.thickness = h.GetOr<int>("thickness", line.thickness);
      h.Finish();
      panel.horizontal_lines.push_back(line);
    }
  }
  if (m.Has("series")) {
    for (const YamlMap& s : m.MapList("series")) {
      ChartSeries series;
      series.label = s.GetOr<std::string>("label", "");
      series.colour = ReadColour(s, "colour", series.colour);
      series.dashed = s.GetOr<bool>("dashed", series.dashed);
      series.thickness = s.GetOr<int>("thickness", series.thickness);
      if (!s.Has("x") || !s.Has("y")) s.Fail("", "a series needs both x and y");
      series.x = ReadNumbers(s, s.node()["x"], "x");
      series.y = ReadNumbers(s, s.node()["y"], "y");
      s.Finish();
      panel.series.push_back(std::move(series));
    }
  }
  m.Finish();
  return panel;
}

}  // namespace

void ValidateLineChart(const LineChart& chart) {
  ValidateGeometry(chart);
  for (size_t p = 0; p < chart.panels.size(); ++p) ValidatePanel(chart, p);
}

Bgr8 ChartColour(int index) {
  static const Bgr8 palette[10] = {
      Bgr8::FromRgb(31, 119, 180), Bgr8::FromRgb(214, 39, 40),   Bgr8::FromRgb(44, 160, 44),
      Bgr8::FromRgb(255, 127, 14), Bgr8::FromRgb(148, 103, 189), Bgr8::FromRgb(140, 86, 75),
      Bgr8::FromRgb(227, 119, 194), Bgr8::FromRgb(127, 127, 127), Bgr8::FromRgb(188, 189, 34),
      Bgr8::FromRgb(23, 190, 207)};
  return palette[((index % 10) + 10) % 10];
}

std::string LineChartYaml(const LineChart& chart) {
  ValidateLineChart(chart);
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "format" << YAML::Value << kFormat;
  y << YAML::Key << "title" << YAML::Value << YAML::DoubleQuoted << chart.title;
  y << YAML::Key << "x_label" << YAML::Value << YAML::DoubleQuoted << chart.x_label;
  y << YAML::Key << "shaded_label" << YAML::Value << YAML::DoubleQuoted << chart.shaded_label;
  y << YAML::Key << "columns" << YAML::Value << chart.columns;
  y << YAML::Key << "width" << YAML::Value << chart.width;
  y << YAML::Key << "panel_height" << YAML::Value << chart.panel_height;
  if (!std::isnan(chart.x_min)) {
    y << YAML::Key << "x_min" << YAML::Value << SpecNumber(chart.x_min);
    y << YAML::Key << "x_max" << YAML::Value << SpecNumber(chart.x_max);
  }
  y << YAML::Key << "panels" << YAML::Value << YAML::BeginSeq;
  for (const ChartPanel& panel : chart.panels) EmitPanel(y, panel);
  y << YAML::EndSeq << YAML::EndMap;
  LEGTRACK_CHECK(y.good()) << "chart spec emitter: " << y.GetLastError();
  return std::string("# A line chart (render/chart.h); draw it with: legtrack-plot THIS.yaml OUT.png\n") + y.c_str() +
         "\n";
}

void WriteLineChartYaml(const std::filesystem::path& path, const LineChart& chart) {
  WriteFileAtomically(path, LineChartYaml(chart));
}

LineChart ReadLineChartYaml(const std::filesystem::path& path) {
  const YamlFile file = YamlFile::Load(path);
  const YamlMap root = file.RootMap();
  const std::string format = root.Get<std::string>("format");
  if (format != kFormat) {
    root.Fail("format", "'" + format + "' is not a chart spec of this program",
              std::string("Expected 'format: ") + kFormat + "'");
  }
  LineChart chart;
  chart.title = root.GetOr<std::string>("title", "");
  chart.x_label = root.GetOr<std::string>("x_label", "");
  chart.shaded_label = root.GetOr<std::string>("shaded_label", "");
  chart.columns = root.GetOr<int>("columns", chart.columns);
  chart.width = root.GetOr<int>("width", chart.width);
  chart.panel_height = root.GetOr<int>("panel_height", chart.panel_height);
  chart.x_min = ReadNumber(root, "x_min", chart.x_min);
  chart.x_max = ReadNumber(root, "x_max", chart.x_max);
  for (const YamlMap& panel : root.MapList("panels")) chart.panels.push_back(ReadPanel(panel));
  root.Finish();
  ValidateLineChart(chart);
  return chart;
}

std::filesystem::path ChartSpecPath(const std::filesystem::path& png) {
  std::filesystem::path spec = png;
  spec.replace_extension(".chart.yaml");
  return spec;
}

}  // namespace legtrack
