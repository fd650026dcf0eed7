// Why a trial's frames were flagged, for people: the per-frame causes of the inverse kinematics
// (capture/inverse_kinematics.h IkFrameResult::flag_causes) grouped by what flagged them, counted,
// most frequent first, with the frames they cover and what to do. legtrack-convert prints a line per
// trial with flagged frames under its table (FlagReasonSummary::BriefReport) and records the groups in
// convert.yaml (`flag_reasons`).
//
// A group is one kind of cause on one segment with one shortfall ("foot_l has 1 of the 2 markers
// needed"); the markers missing differ from frame to frame and are counted within the group. A frame
// with several causes (two segments short at once) counts in each of their groups, so the groups'
// frames can add up to more than the flagged frames.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "capture/inverse_kinematics.h"

namespace legtrack {

// Runs of consecutive frames, [first, last] (frame indices, inclusive), and the same in time.
struct FrameRuns {
  std::vector<std::pair<int, int>> frames;
  std::vector<std::pair<double, double>> times;  // s; empty when the trial's times are not one per frame
};

struct FlagReasonGroup {
  // What the group's frames share: their cause with `missing` left empty (the markers are below).
  IkFlagCause cause;
  int num_frames = 0;
  FrameRuns runs;  // the group's frames
  // The markers missing in the group's frames, most often missing first (ties in IK marker order).
  struct Marker {
    std::string name;
    int frames = 0;      // of the group's frames, those missing it
    int gap_frames = 0;  // of those, the ones inside its valid span (IkTrialResult::marker_valid_span):
                         // a gap to fill; the rest are before its first or after its last sample
    bool recorded = true;  // false: no valid sample in the whole trial (absent from the recording)
  };
  std::vector<Marker> missing;

  // The cause without the markers: "foot_l has 1 of the 2 markers needed", "no marker of the set seen".
  std::string Reason() const;
  // Whether any of its missing markers is missing in a gap (a frame to win back by gap filling).
  bool HasGaps() const;
  // What to do, one clause: for no marker seen "out of view: nothing to fix"; for a segment short of
  // markers "gap-fill LCAL, LMT1" (the markers with gap frames, most first; "(the others not in view
  // yet or any more)" when it also has those), "not in view yet or any more: nothing to fix" (no gap
  // frames), or for markers the trial never records "RTH2 never recorded: give a marker set with the
  // recording's markers on thigh_r" and the tool's marker-set option; "put a pelvis marker off the
  // line of the others"; "report the trial" for the solver.
  std::string Remedy() const;
};

struct FlagReasonSummary {
  std::string trial;
  int num_frames = 0;
  int num_flagged = 0;
  // The flagged frames in three classes, which add up to num_flagged:
  int num_no_markers = 0;   // no marker of the set seen (the subject out of view)
  // Markers seen, but every marker missing on a short segment is before its first or after its last
  // sample (IkTrialResult::marker_valid_span; a marker never recorded does not count as such): the
  // subject partly in view, entering or leaving.
  int num_partly_in_view = 0;
  int num_other = 0;  // the rest: a marker missing in a gap, a pelvis on a line, the solver
  FrameRuns out_of_view;  // the frames of the first two classes
  std::vector<FlagReasonGroup> groups;  // most frames first; ties: the earlier first frame first

  // One line (empty when no frame is flagged), e.g.
  //   "walking2.c3d: 708 of 1249 frames flagged: 708 out of view (252 with no marker seen, 456 partly
  //   in view; t 0.00-1.55, 3.72-4.99 s): nothing to fix; most often short:
  //   shank_r has 0 of the 2 markers needed (281 frames), foot_l has 0 of the 2 markers needed (271)"
  //   "sim.trc: 6 of 101 frames flagged: 5 pelvis has 1 of the 3 markers needed (missing RASI 5, LASI
  //   5; t 0.33-0.40 s): gap-fill RASI, LASI; 1 foot_r has 1 of the 2 markers needed (...): ..."
  // The out-of-view frames first, then up to `max_groups` (>= 1) of the groups that name something to
  // do (a marker in a gap, a pelvis on a line, the solver), each with at most 3 runs (time ranges, or
  // frame ranges without times) and the span of the rest; with none such, the 2 most frequent groups.
  std::string BriefReport(int max_groups = 3) const;
};

// Groups the flagged frames of `ik` by their causes (frames flagged without a cause, which SolveTrial
// does not produce, count in a group of kind kSolver with the message "no cause recorded"). A missing
// marker counts as in a gap when ik.marker_valid_span says so (as out of view without one).
FlagReasonSummary SummarizeFlagReasons(const IkTrialResult& ik);

}  // namespace legtrack
