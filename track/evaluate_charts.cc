#include "track/evaluate_charts.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>
#include <string>

#include "core/csv.h"

namespace legtrack {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Bgr8 kReferenceColour = Bgr8::FromRgb(0, 0, 0);

// The runs' colours: the first six Tableau colours (render/chart.h's ChartColour), then around again.
Bgr8 RunColour(size_t index) {
  static const Bgr8 palette[] = {Bgr8::FromRgb(31, 119, 180), Bgr8::FromRgb(214, 39, 40), Bgr8::FromRgb(44, 160, 44),
                                 Bgr8::FromRgb(255, 127, 14), Bgr8::FromRgb(148, 103, 189), Bgr8::FromRgb(140, 86, 75)};
  return palette[index % std::size(palette)];
}

ChartSeries Series(const std::string& label, const Bgr8& colour, int thickness = 2) {
  ChartSeries s;
  s.label = label;
  s.colour = colour;
  s.thickness = thickness;
  return s;
}

ChartHorizontalLine Line(double y, const std::string& label) {
  ChartHorizontalLine line;
  line.y = y;
  line.label = label;
  return line;
}

// The time of a frame number within a run's compared frames (its first, last, or NaN).
double TimeOfFrame(const RunEvaluation& run, int frame) {
  for (size_t k = 0; k < run.frame.size(); ++k) {
    if (run.frame[k] == frame) return run.time[k];
  }
  return kNaN;
}

std::vector<ChartShadedRange> LostRanges(const RunEvaluation& run) {
  // Half a frame interval either side, so that a single frame shows.
  const double half = run.time.size() >= 2 ? 0.5 * (run.time.back() - run.time.front()) / static_cast<double>(run.time.size() - 1) : 0.0;
  std::vector<ChartShadedRange> ranges;
  for (const auto& [first, last] : run.loss.ranges) {
    const double begin = TimeOfFrame(run, first), end = TimeOfFrame(run, last);
    if (std::isfinite(begin) && std::isfinite(end)) ranges.push_back({begin - half, end + half});
  }
  return ranges;
}

ChartPanel ErrorPanel(const RunEvaluation& run, int joint) {
  ChartPanel panel;
  panel.title = std::string(kJointNames[joint]) + " error";
  panel.y_label = "deg";
  ChartSeries s = Series(run.label, RunColour(0));
  for (size_t k = 0; k < run.frame.size(); ++k) {
    s.x.push_back(run.time[k]);
    s.y.push_back(run.joint_error[k](joint));
  }
  panel.series.push_back(std::move(s));
  panel.horizontal_lines.push_back(Line(0.0, ""));
  if (joint == kKneeAngleR || joint == kKneeAngleL) {
    const std::string threshold = FormatDouble(run.loss_threshold);
    panel.horizontal_lines.push_back(Line(run.loss_threshold, std::string("+").append(threshold)));
    panel.horizontal_lines.push_back(Line(-run.loss_threshold, std::string("-").append(threshold)));
  }
  panel.y_include = {0.0};
  panel.min_y_span = 2.0;
  panel.shaded = LostRanges(run);
  return panel;
}

ChartPanel PelvisPanel(const RunEvaluation& run, bool distance) {
  ChartPanel panel;
  panel.title = distance ? "pelvis position error (3-D distance)" : "pelvis orientation error";
  panel.y_label = distance ? "cm" : "deg";
  ChartSeries s = Series(run.label, RunColour(0));
  for (size_t k = 0; k < run.frame.size(); ++k) {
    s.x.push_back(run.time[k]);
    s.y.push_back(distance ? 100.0 * run.pelvis_distance_error[k] : run.pelvis_orientation_error[k]);
  }
  panel.series.push_back(std::move(s));
  panel.y_include = {0.0};
  panel.min_y_span = distance ? 1.0 : 2.0;
  panel.shaded = LostRanges(run);
  return panel;
}

bool Compared(const RunEvaluation& run, int joint) { return std::isfinite(run.RmseOf(joint)); }

}  // namespace

LineChart KneeAnglesChart(const ComparedMotion& reference, const std::vector<const ComparedMotion*>& tracked,
                          const std::vector<RunEvaluation>& runs) {
  LineChart chart;
  chart.title = "Knee flexion: reference against " + std::string(runs.size() == 1 ? "the tracked run" : "the tracked runs");
  chart.x_label = "reference time (s)";
  chart.columns = 1;
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
  for (const RunEvaluation& run : runs) {
    if (run.reference_time.empty()) continue;
    x_min = std::min(x_min, run.reference_time.front());
    x_max = std::max(x_max, run.reference_time.back());
  }
  if (x_max > x_min) {
    chart.x_min = x_min;
    chart.x_max = x_max;
  }
  for (const int joint : {static_cast<int>(kKneeAngleR), static_cast<int>(kKneeAngleL)}) {
    ChartPanel panel;
    panel.title = joint == kKneeAngleR ? "right knee flexion" : "left knee flexion";
    panel.y_label = "deg";
    if (reference.present[joint]) {
      ChartSeries ref = Series("reference", kReferenceColour, 3);
      for (size_t i = 0; i < reference.NumFrames(); ++i) {
        if (reference.times[i] < x_min || reference.times[i] > x_max) continue;
        ref.x.push_back(reference.times[i]);
        ref.y.push_back(reference.angles[i](joint) * kDegPerRad);
      }
      panel.series.push_back(std::move(ref));
    }
    for (size_t r = 0; r < runs.size(); ++r) {
      if (!tracked[r]->present[joint]) continue;
      ChartSeries s = Series(runs[r].label, RunColour(r));
      for (size_t i = 0; i < tracked[r]->NumFrames(); ++i) {
        s.x.push_back(tracked[r]->times[i] + runs[r].alignment.lag);
        s.y.push_back(tracked[r]->angles[i](joint) * kDegPerRad);
      }
      panel.series.push_back(std::move(s));
    }
    panel.y_include = {0.0};
    panel.min_y_span = 10.0;
    chart.panels.push_back(std::move(panel));
  }
  return chart;
}

LineChart JointErrorChart(const RunEvaluation& run) {
  LineChart chart;
  chart.title = "Errors of " + run.label + " (tracked - reference)";
  chart.x_label = "tracked time (s)";
  chart.columns = 2;
  chart.shaded_label = run.loss.lost ? "knee off by more than " + FormatDouble(run.loss_threshold) + " deg" : "";
  for (const JointKind& pair : kJointKinds) {
    const bool right = Compared(run, pair.right), left = Compared(run, pair.left);
    if (!right && !left) continue;
    // Both cells of the row, so that the right side stays in the left column.
    chart.panels.push_back(right ? ErrorPanel(run, pair.right) : ChartPanel{});
    chart.panels.push_back(left ? ErrorPanel(run, pair.left) : ChartPanel{});
    if (!right) chart.panels[chart.panels.size() - 2].title = std::string(kJointNames[pair.right]) + ": not compared";
    if (!left) chart.panels.back().title = std::string(kJointNames[pair.left]) + ": not compared";
  }
  if (run.pelvis) {
    chart.panels.push_back(PelvisPanel(run, true));
    chart.panels.push_back(PelvisPanel(run, false));
  }
  return chart;
}

}  // namespace legtrack
