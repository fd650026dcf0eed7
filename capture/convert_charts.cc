#include "capture/convert_charts.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <tuple>

namespace legtrack {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kToDegrees = 180.0 / M_PI;
const Bgr8 kRightColour = Bgr8::FromRgb(214, 39, 40);  // red
const Bgr8 kLeftColour = Bgr8::FromRgb(31, 119, 180);  // blue

ChartSeries Series(const std::string& label, const Bgr8& colour, bool dashed) {
  ChartSeries s;
  s.label = label;
  s.colour = colour;
  s.dashed = dashed;
  return s;
}

// Our angle j in degrees per frame, NaN where flagged.
ChartSeries OurAngle(const IkTrialResult& ik, int joint, const std::string& label, const Bgr8& colour) {
  ChartSeries s = Series(label, colour, false);
  for (size_t f = 0; f < ik.frames.size(); ++f) {
    s.x.push_back(ik.times[f]);
    s.y.push_back(ik.frames[f].flagged ? kNaN : ik.frames[f].pose.angles[joint] * kToDegrees);
  }
  return s;
}

// Whether the joint has exactly one value in every solved frame, into `value`: held there (--lock at
// 0, a coordinate the model locks at its value), as IK never lands on one value twice by itself;
// false when no frame was solved.
bool HeldConstant(const IkTrialResult& ik, int joint, double* value) {
  int solved = 0;
  for (const IkFrameResult& frame : ik.frames) {
    if (frame.flagged) continue;
    if (solved > 0 && frame.pose.angles[joint] != *value) return false;
    *value = frame.pose.angles[joint];
    ++solved;
  }
  return solved >= 2 || (solved == 1 && *value == 0.0);  // one solved frame: exactly 0 only
}

std::string HeldText(double value) {
  if (value == 0.0) return "held at 0";
  char text[48];
  std::snprintf(text, sizeof(text), "held at %.1f deg", value * kToDegrees);
  return text;
}

}  // namespace

std::vector<ChartShadedRange> FlaggedFrameRanges(const IkTrialResult& ik) {
  std::vector<double> intervals;
  for (size_t f = 1; f < ik.times.size(); ++f) intervals.push_back(ik.times[f] - ik.times[f - 1]);
  double dt = 0.0;
  if (!intervals.empty()) {
    std::nth_element(intervals.begin(), intervals.begin() + intervals.size() / 2, intervals.end());
    dt = intervals[intervals.size() / 2];
  }
  std::vector<ChartShadedRange> ranges;
  for (size_t f = 0; f < ik.frames.size();) {
    if (!ik.frames[f].flagged) {
      ++f;
      continue;
    }
    size_t end = f;
    while (end + 1 < ik.frames.size() && ik.frames[end + 1].flagged) ++end;
    ranges.push_back({ik.times[f] - 0.5 * dt, ik.times[end] + 0.5 * dt});
    f = end + 1;
  }
  return ranges;
}

LineChart TrialAnglesChart(const ConvertedTrial& trial) {
  LineChart chart;
  chart.title = trial.input.trial.filename().string() + ": joint angles (deg)";
  if (trial.reference) chart.title += " vs " + trial.reference->source.filename().string() + " (dashed)";
  chart.x_label = "time (s)";
  chart.columns = 2;
  chart.shaded_label = "flagged frames";
  const std::vector<ChartShadedRange> flagged = FlaggedFrameRanges(trial.ik);
  int time_column = -1;
  double to_degrees = 1.0;
  if (trial.reference) {
    time_column = trial.reference->ColumnIndex("time");
    to_degrees = trial.reference->in_degrees ? 1.0 : kToDegrees;
  }
  for (const JointKind& kind : kJointKinds) {
    ChartPanel panel;
    panel.title = kind.title;
    // A flat line at 0 reads as a failed fit unless the title says the joint was held there.
    double right_value = 0.0, left_value = 0.0;
    const bool right_held = HeldConstant(trial.ik, kind.right, &right_value);
    const bool left_held = HeldConstant(trial.ik, kind.left, &left_value);
    if (right_held && left_held && HeldText(right_value) == HeldText(left_value)) {
      panel.title += " (" + HeldText(right_value) + ")";
    } else if (right_held && left_held) {
      panel.title += " (right " + HeldText(right_value) + ", left " + HeldText(left_value) + ")";
    } else if (right_held || left_held) {
      panel.title += right_held ? " (right " + HeldText(right_value) + ")" : " (left " + HeldText(left_value) + ")";
    }
    panel.y_label = "deg";
    panel.min_y_span = 10.0;  // a locked or nearly still joint stays a flat line, not magnified noise
    panel.shaded = flagged;
    panel.series.push_back(OurAngle(trial.ik, kind.right, "right", kRightColour));
    panel.series.push_back(OurAngle(trial.ik, kind.left, "left", kLeftColour));
    if (trial.reference && time_column >= 0) {
      for (const auto& [joint, label, colour] : {std::tuple{kind.right, "right, reference", kRightColour},
                                                 std::tuple{kind.left, "left, reference", kLeftColour}}) {
        const int column = trial.reference->ColumnIndex(std::string(kJointNames[joint]));
        if (column < 0) continue;
        const bool knee = joint == kKneeAngleR || joint == kKneeAngleL;
        const double sign = knee && trial.reference_knee_flexion_negative ? -1.0 : 1.0;
        ChartSeries s = Series(label, colour, true);
        for (const auto& row : trial.reference->rows) {
          s.x.push_back(row[time_column]);
          s.y.push_back(sign * to_degrees * row[column]);
        }
        panel.series.push_back(std::move(s));
      }
    }
    chart.panels.push_back(std::move(panel));
  }
  return chart;
}

LineChart TrialMarkerErrorChart(const ConvertedTrial& trial) {
  const bool any_excluded = trial.ik.summary.num_excluded_markers > 0;
  LineChart chart;
  chart.title = trial.input.trial.filename().string() + ": marker errors (mm)" + (any_excluded ? "" : ", markers fitted by IK");
  chart.x_label = "time (s)";
  chart.shaded_label = "flagged frames";
  // One panel of a frame's RMS and max: the fitted markers' (excluded = false) or the excluded ones'.
  auto error_panel = [&](bool excluded) {
    ChartPanel panel;
    panel.y_label = "mm";
    panel.y_include = {0.0};
    panel.shaded = FlaggedFrameRanges(trial.ik);
    if (any_excluded) {
      panel.title = excluded ? "markers excluded from the fit (seen, not fitted)" : "markers fitted";
    }
    ChartSeries rms = Series("RMS", kLeftColour, false), max = Series("max", kRightColour, false);
    for (size_t f = 0; f < trial.ik.frames.size(); ++f) {
      const IkFrameResult& r = trial.ik.frames[f];
      rms.x.push_back(trial.ik.times[f]);
      max.x.push_back(trial.ik.times[f]);
      rms.y.push_back(r.flagged ? kNaN : 1000.0 * (excluded ? r.excluded_rms_error : r.rms_error));
      max.y.push_back(r.flagged ? kNaN : 1000.0 * (excluded ? r.excluded_max_error : r.max_error));
    }
    panel.series = {rms, max};
    return panel;
  };
  ChartPanel fitted = error_panel(false);
  // OpenSim's IK guidelines (OpenSim documentation, "Getting Started with Inverse Kinematics").
  fitted.horizontal_lines.push_back({20.0, "RMS guideline 2 cm", kLeftColour, true, 1});
  fitted.horizontal_lines.push_back({40.0, "max guideline 4 cm", kRightColour, true, 1});
  chart.panels.push_back(std::move(fitted));
  if (any_excluded) chart.panels.push_back(error_panel(true));
  return chart;
}

}  // namespace legtrack
