#include "capture/flag_reasons.h"

#include <algorithm>
#include <iomanip>
#include <map>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "core/text.h"

namespace legtrack {
namespace {

// The missing markers named in a report line, at most.
constexpr size_t kMaxMarkersNamed = 4;
// The runs of frames listed in a report line, at most (then the span of the rest).
constexpr size_t kMaxRunsListed = 3;

// The first kMaxMarkersNamed of `missing` (those with gap frames only, when `gaps`), with their frames
// when `with_counts`.
std::string MarkerList(const std::vector<FlagReasonGroup::Marker>& missing, bool with_counts, bool gaps = false) {
  std::vector<std::string> names;
  size_t total = 0;
  for (const FlagReasonGroup::Marker& m : missing) {
    if (gaps && m.gap_frames == 0) continue;
    if (++total > kMaxMarkersNamed) continue;
    names.push_back(with_counts ? m.name + " " + std::to_string(gaps ? m.gap_frames : m.frames) : m.name);
  }
  if (total > kMaxMarkersNamed) names.push_back("+" + std::to_string(total - kMaxMarkersNamed) + " more");
  return Join(names);
}

std::string Seconds(double t) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << t;
  return s.str();
}

// "t 0.00-1.53 s, 3.74-4.99 s" or "frames 0-383, 935-1248"; past kMaxRunsListed runs the rest as one span.
std::string Ranges(const FrameRuns& runs) {
  const bool timed = !runs.times.empty() && runs.times.size() == runs.frames.size();
  const size_t n = runs.frames.size();
  auto run = [&](size_t first, size_t last) {  // from the start of run `first` to the end of run `last`
    if (timed) {
      const double a = runs.times[first].first, b = runs.times[last].second;
      return a == b ? Seconds(a) : Seconds(a) + "-" + Seconds(b);
    }
    const int a = runs.frames[first].first, b = runs.frames[last].second;
    return a == b ? std::to_string(a) : std::to_string(a) + "-" + std::to_string(b);
  };
  std::vector<std::string> parts;
  for (size_t i = 0; i < n && i < kMaxRunsListed; ++i) parts.push_back(run(i, i));
  const std::string unit = timed ? " s" : "";
  const bool one_frame = n == 1 && runs.frames[0].first == runs.frames[0].second;
  std::string out = (timed ? "t " : (one_frame ? "frame " : "frames ")) + Join(parts) + unit;
  if (n > kMaxRunsListed) {
    out += " and " + std::to_string(n - kMaxRunsListed) + " more runs within " + run(kMaxRunsListed, n - 1) + unit;
  }
  return out;
}

void AddFrame(int frame, FrameRuns* runs) {
  if (!runs->frames.empty() && runs->frames.back().second == frame - 1) {
    runs->frames.back().second = frame;
  } else {
    runs->frames.emplace_back(frame, frame);
  }
}

void AddTimes(const std::vector<double>& times, FrameRuns* runs) {
  runs->times.clear();
  for (const auto& [first, last] : runs->frames) runs->times.emplace_back(times[first], times[last]);
}

// Whether a cause is a marker shortfall whose group names something to do.
bool IsActionable(const FlagReasonGroup& g) {
  switch (g.cause.kind) {
    case IkFlagCause::Kind::kNoMarkers:
      return false;
    case IkFlagCause::Kind::kPelvisStart:
      if (g.cause.num_seen >= g.cause.num_needed) return true;  // on a line
      [[fallthrough]];
    case IkFlagCause::Kind::kSegmentMarkers:
      return g.missing.empty() || g.HasGaps() ||
             std::any_of(g.missing.begin(), g.missing.end(), [](const FlagReasonGroup::Marker& m) { return !m.recorded; });
    case IkFlagCause::Kind::kSolver:
      return true;
  }
  return true;
}

}  // namespace

std::string FlagReasonGroup::Reason() const {
  return cause.ToString();  // `missing` empty: no marker list
}

bool FlagReasonGroup::HasGaps() const {
  return std::any_of(missing.begin(), missing.end(), [](const Marker& m) { return m.gap_frames > 0; });
}

std::string FlagReasonGroup::Remedy() const {
  const bool gaps = HasGaps();
  const bool edges = std::any_of(missing.begin(), missing.end(), [](const Marker& m) { return m.gap_frames < m.frames; });
  switch (cause.kind) {
    case IkFlagCause::Kind::kNoMarkers:
      return "out of view: nothing to fix";
    case IkFlagCause::Kind::kPelvisStart:
      if (cause.num_seen >= cause.num_needed) return "put a " + cause.segment + " marker off the line of the others";
      [[fallthrough]];
    case IkFlagCause::Kind::kSegmentMarkers:
      if (missing.empty()) return "put more markers on " + cause.segment;
      if (!gaps) {
        std::vector<std::string> never;
        for (const Marker& m : missing) {
          if (!m.recorded) never.push_back(m.name);
        }
        if (!never.empty()) {
          return Join(never) + " never recorded: give a marker set with the recording's markers on " + cause.segment +
                 " (--marker-set FILE)";
        }
        return "not in view yet or any more: nothing to fix";
      }
      return "gap-fill " + MarkerList(missing, false, true) + (edges ? " (the others not in view yet or any more)" : "");
    case IkFlagCause::Kind::kSolver:
      return "the solver found no usable pose: report the trial";
  }
  return "";
}

std::string FlagReasonSummary::BriefReport(int max_groups) const {
  LEGTRACK_CHECK(max_groups >= 1) << "max_groups " << max_groups;
  if (num_flagged == 0) return "";
  std::ostringstream s;
  s << trial << ": " << num_flagged << " of " << CountOf(num_frames, "frame") << " flagged";
  std::string sep = ": ";
  const int out_of_view_frames = num_no_markers + num_partly_in_view;
  if (out_of_view_frames > 0) {
    s << sep << out_of_view_frames << " out of view (";
    if (num_no_markers > 0) s << num_no_markers << " with no marker seen" << (num_partly_in_view > 0 ? ", " : "");
    if (num_partly_in_view > 0) s << num_partly_in_view << " partly in view";
    s << "; " << Ranges(out_of_view) << "): nothing to fix";
    sep = "; ";
  }
  int listed = 0, actionable = 0;
  for (const FlagReasonGroup& g : groups) {
    if (!IsActionable(g)) continue;
    ++actionable;
    if (listed >= max_groups) continue;
    ++listed;
    s << sep << g.num_frames << " " << g.Reason() << " (";
    if (!g.missing.empty()) s << "missing " << MarkerList(g.missing, true) << "; ";
    s << Ranges(g.runs) << "): " << g.Remedy();
    sep = "; ";
  }
  if (actionable > listed) s << "; " << CountOf(actionable - listed, "more reason") << " in convert.yaml";
  if (actionable == 0) {
    // Nothing to do: say which segments were short most often.
    std::vector<std::string> top;
    for (const FlagReasonGroup& g : groups) {
      if (g.cause.kind == IkFlagCause::Kind::kNoMarkers || top.size() == 2) continue;
      top.push_back(g.Reason() + " (" + (top.empty() ? CountOf(g.num_frames, "frame") : std::to_string(g.num_frames)) + ")");
    }
    if (!top.empty()) s << "; most often short: " << Join(top);
  }
  return s.str();
}

namespace {

// The flagged frames grouped by cause while SummarizeFlagReasons reads them.
struct FlagGrouping {
  explicit FlagGrouping(const IkTrialResult& trial) : ik(trial) {
    for (size_t i = 0; i < ik.marker_names.size(); ++i) marker_order.emplace(ik.marker_names[i], i);
  }
  // A marker's valid span ({-1, -1}: never recorded, or not known).
  std::pair<int, int> SpanOf(const std::string& marker) const {
    const auto order = marker_order.find(marker);
    if (order == marker_order.end() || order->second >= ik.marker_valid_span.size()) return std::make_pair(-1, -1);
    return ik.marker_valid_span[order->second];
  }
  // A marker's place in the IK marker order, for ties (after every IK marker if not one).
  size_t Order(const std::string& name) const {
    const auto it = marker_order.find(name);
    return it == marker_order.end() ? marker_order.size() : it->second;
  }

  const IkTrialResult& ik;
  FlagReasonSummary out;
  // Group key: kind, segment, seen, needed, solver message.
  using Key = std::tuple<int, std::string, int, int, std::string>;
  std::map<Key, size_t> index;  // into out.groups
  std::vector<std::map<std::string, std::pair<int, int>>> missing_counts;  // per group: frames, gap frames
  std::map<std::string, size_t> marker_order;  // IK marker order, for ties
};

// Cause `c` of flagged frame `frame_index` into its group, with its missing markers; false unless it
// is a shortfall whose missing markers are all out of their valid spans.
bool AddCause(const IkFlagCause& c, int frame_index, FlagGrouping* grouping) {
  const FlagGrouping::Key key{static_cast<int>(c.kind), c.segment, c.num_seen, c.num_needed, c.solver_message};
  auto [it, added] = grouping->index.emplace(key, grouping->out.groups.size());
  if (added) {
    FlagReasonGroup g;
    g.cause = c;
    g.cause.missing.clear();
    grouping->out.groups.push_back(std::move(g));
    grouping->missing_counts.emplace_back();
  }
  FlagReasonGroup& g = grouping->out.groups[it->second];
  ++g.num_frames;
  AddFrame(frame_index, &g.runs);
  const bool shortfall = c.kind == IkFlagCause::Kind::kSegmentMarkers ||
                         (c.kind == IkFlagCause::Kind::kPelvisStart && c.num_seen < c.num_needed);
  bool out_of_view = shortfall && !c.missing.empty();
  for (const std::string& m : c.missing) {
    std::pair<int, int>& counts = grouping->missing_counts[it->second][m];  // frames, gap frames
    ++counts.first;
    const auto [first, last] = grouping->SpanOf(m);
    const bool gap = first >= 0 && frame_index > first && frame_index < last;
    counts.second += gap;
    if (gap || first < 0) out_of_view = false;
  }
  return out_of_view;
}

// Flagged frame f: its causes into their groups, the frame counted as without markers, partly in
// view (every cause a shortfall of markers out of their spans) or other.
void AddFlaggedFrame(size_t f, const std::vector<IkFlagCause>& none, FlagGrouping* grouping) {
  const IkFrameResult& frame = grouping->ik.frames[f];
  FlagReasonSummary& out = grouping->out;
  ++out.num_flagged;
  const int frame_index = static_cast<int>(f);
  const std::vector<IkFlagCause>& causes = frame.flag_causes.empty() ? none : frame.flag_causes;
  const bool no_markers = std::any_of(causes.begin(), causes.end(),
                                      [](const IkFlagCause& c) { return c.kind == IkFlagCause::Kind::kNoMarkers; });
  bool all_out_of_view = true;  // every cause a shortfall whose missing markers are all out of their spans
  for (const IkFlagCause& c : causes) {
    if (!AddCause(c, frame_index, grouping)) all_out_of_view = false;
  }
  if (no_markers) {
    ++out.num_no_markers;
  } else if (all_out_of_view) {
    ++out.num_partly_in_view;
  } else {
    ++out.num_other;
  }
  if (no_markers || all_out_of_view) AddFrame(frame_index, &out.out_of_view);
}

// The runs' times, each group's missing markers (most frames first, then in IK order), and the
// groups by frames (then first frame).
void FinishGroups(FlagGrouping* grouping) {
  FlagReasonSummary& out = grouping->out;
  const IkTrialResult& ik = grouping->ik;
  const bool timed = ik.times.size() == ik.frames.size();
  if (timed) AddTimes(ik.times, &out.out_of_view);
  for (size_t g = 0; g < out.groups.size(); ++g) {
    if (timed) AddTimes(ik.times, &out.groups[g].runs);
    auto& missing = out.groups[g].missing;
    for (const auto& [name, counts] : grouping->missing_counts[g]) {
      missing.push_back({name, counts.first, counts.second, grouping->SpanOf(name).first >= 0});
    }
    std::sort(missing.begin(), missing.end(), [&](const FlagReasonGroup::Marker& a, const FlagReasonGroup::Marker& b) {
      if (a.frames != b.frames) return a.frames > b.frames;
      return grouping->Order(a.name) < grouping->Order(b.name);
    });
  }
  std::stable_sort(out.groups.begin(), out.groups.end(), [](const FlagReasonGroup& a, const FlagReasonGroup& b) {
    if (a.num_frames != b.num_frames) return a.num_frames > b.num_frames;
    return a.runs.frames.front().first < b.runs.frames.front().first;
  });
}

}  // namespace

FlagReasonSummary SummarizeFlagReasons(const IkTrialResult& ik) {
  FlagGrouping grouping(ik);
  grouping.out.trial = ik.summary.trial;
  grouping.out.num_frames = static_cast<int>(ik.frames.size());
  IkFlagCause no_cause;
  no_cause.kind = IkFlagCause::Kind::kSolver;
  no_cause.solver_message = "no cause recorded";
  const std::vector<IkFlagCause> none = {no_cause};
  for (size_t f = 0; f < ik.frames.size(); ++f) {
    if (ik.frames[f].flagged) AddFlaggedFrame(f, none, &grouping);
  }
  FinishGroups(&grouping);
  return std::move(grouping.out);
}

}  // namespace legtrack
