// Why frames are flagged (capture/flag_reasons.h, IkFrameResult::flag_causes): markers removed from a
// simulated trial over known frames, and the real walking2.c3d, whose subject is in view for part of
// the trial only, against its per-frame CSV.
#include <gtest/gtest.h>

#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "capture/convert.h"
#include "capture/flag_reasons.h"
#include "capture/inverse_kinematics.h"
#include "capture/marker_set.h"
#include "model/model_generator.h"
#include "tests/capture/simulated_trials.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

constexpr double kDeg = M_PI / 180.0;

using Runs = std::vector<std::pair<int, int>>;

// The simulated trial: plug_in_gait markers of the generic model walking, noise-free, with
//   RTHI and RKNE (both of thigh_r) missing over frames 30-39: a gap,
//   LHEE (foot_l) missing over frames 50-56: a gap,
//   LTOE (foot_l) missing over frames 0-4: before its first sample (not in view yet),
//   every marker missing over frames 70-72: nothing seen.
struct GappedTrial {
  LegModel model = GenerateLegModel({});
  Motion motion = test::NoiseFreeMotion(MotionKind::kWalking, model);
  MarkerRecording recording = test::SimulateMarkers(model, motion, "gapped.trc");
  GappedTrial() {
    for (int f = 30; f < 40; ++f) {
      recording.SetMissing(f, recording.MarkerIndex("RTHI"));
      recording.SetMissing(f, recording.MarkerIndex("RKNE"));
    }
    for (int f = 50; f < 57; ++f) recording.SetMissing(f, recording.MarkerIndex("LHEE"));
    for (int f = 0; f < 5; ++f) recording.SetMissing(f, recording.MarkerIndex("LTOE"));
    for (int f = 70; f < 73; ++f) {
      for (int m = 0; m < recording.NumMarkers(); ++m) recording.SetMissing(f, m);
    }
  }
};

IkTrialResult SolveGapped(const GappedTrial& trial) {
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;  // the frames as recorded (the filter would not bridge the gaps either)
  return SolveTrial(trial.model, BuiltinMarkerSet("plug_in_gait"), trial.recording, options);
}

TEST(FlagReasons, EachFlaggedFrameSaysWhichSegmentHowManyMarkersAndWhichAreMissing) {
  const GappedTrial trial;
  ASSERT_GT(trial.recording.NumFrames(), 80);
  const IkTrialResult ik = SolveGapped(trial);
  std::set<int> expected;
  for (int f = 0; f < 5; ++f) expected.insert(f);
  for (int f = 30; f < 40; ++f) expected.insert(f);
  for (int f = 50; f < 57; ++f) expected.insert(f);
  for (int f = 70; f < 73; ++f) expected.insert(f);
  for (int f = 0; f < static_cast<int>(ik.frames.size()); ++f) {
    EXPECT_EQ(ik.frames[f].flagged, expected.count(f) == 1) << "frame " << f << ": " << ik.frames[f].FlagReason();
    EXPECT_EQ(ik.frames[f].flag_causes.empty(), !ik.frames[f].flagged) << "frame " << f;
  }
  EXPECT_EQ(ik.frames[2].FlagReason(), "foot_l has 1 of the 2 markers needed (missing LTOE)");
  EXPECT_EQ(ik.frames[35].FlagReason(), "thigh_r has 0 of the 2 markers needed (missing RTHI, RKNE)");
  ASSERT_EQ(ik.frames[35].flag_causes.size(), 1u);
  const IkFlagCause& thigh = ik.frames[35].flag_causes[0];
  EXPECT_EQ(thigh.kind, IkFlagCause::Kind::kSegmentMarkers);
  EXPECT_EQ(thigh.segment, "thigh_r");
  EXPECT_EQ(thigh.num_seen, 0);
  EXPECT_EQ(thigh.num_needed, 2);
  EXPECT_EQ(thigh.missing, (std::vector<std::string>{"RTHI", "RKNE"}));
  EXPECT_EQ(ik.frames[53].FlagReason(), "foot_l has 1 of the 2 markers needed (missing LHEE)");
  // Nothing seen: one cause, not one per segment; the next frame starts again from the pelvis markers.
  EXPECT_EQ(ik.frames[71].FlagReason(), "no marker of the set seen");
  ASSERT_EQ(ik.frames[71].flag_causes.size(), 1u);
  EXPECT_EQ(ik.frames[71].flag_causes[0].kind, IkFlagCause::Kind::kNoMarkers);
  EXPECT_NEAR(ik.frames[73].pose.angles[kKneeAngleR], trial.motion.poses[73].angles[kKneeAngleR], 0.1 * kDeg);
  // The markers' spans: LTOE first seen at frame 5, the others at 0; all last seen at the last frame.
  const int last = trial.recording.NumFrames() - 1;
  for (size_t i = 0; i < ik.marker_names.size(); ++i) {
    EXPECT_EQ(ik.marker_valid_span[i], std::make_pair(ik.marker_names[i] == "LTOE" ? 5 : 0, last)) << ik.marker_names[i];
  }
}

TEST(FlagReasons, GroupsCountTheFramesPerSegmentAndShortfallMostFrequentFirst) {
  const GappedTrial trial;
  const IkTrialResult ik = SolveGapped(trial);
  const FlagReasonSummary why = SummarizeFlagReasons(ik);
  EXPECT_EQ(why.trial, "gapped.trc");
  EXPECT_EQ(why.num_frames, trial.recording.NumFrames());
  EXPECT_EQ(why.num_flagged, 25);
  EXPECT_EQ(why.num_no_markers, 3);      // 70-72
  EXPECT_EQ(why.num_partly_in_view, 5);  // 0-4: LTOE not seen yet
  EXPECT_EQ(why.num_other, 17);          // the gaps
  EXPECT_EQ(why.out_of_view.frames, (Runs{{0, 4}, {70, 72}}));
  ASSERT_EQ(why.groups.size(), 3u);

  const FlagReasonGroup& foot = why.groups[0];  // 12 frames
  EXPECT_EQ(foot.Reason(), "foot_l has 1 of the 2 markers needed");
  EXPECT_EQ(foot.cause.kind, IkFlagCause::Kind::kSegmentMarkers);
  EXPECT_EQ(foot.cause.segment, "foot_l");
  EXPECT_EQ(foot.cause.num_seen, 1);
  EXPECT_EQ(foot.cause.num_needed, 2);
  EXPECT_EQ(foot.num_frames, 12);
  EXPECT_EQ(foot.runs.frames, (Runs{{0, 4}, {50, 56}}));
  ASSERT_EQ(foot.missing.size(), 2u);
  EXPECT_EQ(foot.missing[0].name, "LHEE");  // 7 frames, all in its gap
  EXPECT_EQ(foot.missing[0].frames, 7);
  EXPECT_EQ(foot.missing[0].gap_frames, 7);
  EXPECT_EQ(foot.missing[1].name, "LTOE");  // 5 frames, before its first sample
  EXPECT_EQ(foot.missing[1].frames, 5);
  EXPECT_EQ(foot.missing[1].gap_frames, 0);
  EXPECT_EQ(foot.Remedy(), "gap-fill LHEE (the others not in view yet or any more)");

  const FlagReasonGroup& thigh = why.groups[1];  // 10 frames
  EXPECT_EQ(thigh.Reason(), "thigh_r has 0 of the 2 markers needed");
  EXPECT_EQ(thigh.num_frames, 10);
  EXPECT_EQ(thigh.runs.frames, (Runs{{30, 39}}));
  ASSERT_EQ(thigh.missing.size(), 2u);
  EXPECT_EQ(thigh.missing[0].name, "RTHI");  // a tie: in the set's order
  EXPECT_EQ(thigh.missing[1].name, "RKNE");
  EXPECT_EQ(thigh.missing[1].gap_frames, 10);
  EXPECT_EQ(thigh.Remedy(), "gap-fill RTHI, RKNE");

  const FlagReasonGroup& none = why.groups[2];
  EXPECT_EQ(none.Reason(), "no marker of the set seen");
  EXPECT_EQ(none.num_frames, 3);
  EXPECT_EQ(none.runs.frames, (Runs{{70, 72}}));
  EXPECT_TRUE(none.missing.empty());
  EXPECT_EQ(none.Remedy(), "out of view: nothing to fix");

  // The terminal line, times from the trial's own.
  auto t = [&](int f) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(2) << trial.recording.Time(f);
    return s.str();
  };
  EXPECT_EQ(t(30) + "-" + t(39), "0.50-0.65");  // the README's example (60 Hz)
  EXPECT_EQ(why.BriefReport(),
            "gapped.trc: 25 of " + std::to_string(trial.recording.NumFrames()) +
                " frames flagged: 8 out of view (3 with no marker seen, 5 partly in view; t " + t(0) + "-" + t(4) + ", " +
                t(70) + "-" + t(72) + " s): nothing to fix; 12 foot_l has 1 of the 2 markers needed (missing LHEE 7, "
                "LTOE 5; t " + t(0) + "-" + t(4) + ", " + t(50) + "-" + t(56) + " s): gap-fill LHEE (the others not in "
                "view yet or any more); 10 thigh_r has 0 of the 2 markers needed (missing RTHI 10, RKNE 10; t " + t(30) +
                "-" + t(39) + " s): gap-fill RTHI, RKNE");
  const std::string one = why.BriefReport(1);
  EXPECT_TRUE(one.ends_with("gap-fill LHEE (the others not in view yet or any more); 1 more reason in convert.yaml")) << one;
}

TEST(FlagReasons, AMarkerNeverRecordedIsNeitherAGapNorOutOfView) {
  const LegModel model = GenerateLegModel({});
  const Motion motion = test::NoiseFreeMotion(MotionKind::kWalking, model);
  MarkerRecording recording = test::SimulateMarkers(model, motion, "no_rkne.trc");
  for (int f = 0; f < recording.NumFrames(); ++f) recording.SetMissing(f, recording.MarkerIndex("RKNE"));
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  const IkTrialResult ik = SolveTrial(model, BuiltinMarkerSet("plug_in_gait"), recording, options);
  const FlagReasonSummary why = SummarizeFlagReasons(ik);
  EXPECT_EQ(why.num_flagged, recording.NumFrames());
  EXPECT_EQ(why.num_other, recording.NumFrames());
  EXPECT_EQ(why.num_partly_in_view, 0);
  ASSERT_EQ(why.groups.size(), 1u);
  EXPECT_EQ(why.groups[0].Reason(), "thigh_r has 1 of the 2 markers needed");
  ASSERT_EQ(why.groups[0].missing.size(), 1u);
  EXPECT_FALSE(why.groups[0].missing[0].recorded);
  EXPECT_EQ(why.groups[0].Remedy(),
            "RKNE never recorded: give a marker set with the recording's markers on thigh_r (--marker-set FILE)");
  EXPECT_NE(why.BriefReport().find("): RKNE never recorded"), std::string::npos) << why.BriefReport();
}

TEST(FlagReasons, APelvisOnALineCannotStartTheFrame) {
  const LegModel model = GenerateLegModel({});
  const Motion motion = test::NoiseFreeMotion(MotionKind::kWalking, model);
  MarkerRecording recording = test::SimulateMarkers(model, motion, "line.trc");
  // Frame 0, where the IK starts from the pelvis markers: RPSI between the ASIS, LPSI missing.
  const int rasi = recording.MarkerIndex("RASI"), lasi = recording.MarkerIndex("LASI");
  recording.SetPosition(0, recording.MarkerIndex("RPSI"), 0.5 * (recording.Position(0, rasi) + recording.Position(0, lasi)));
  recording.SetMissing(0, recording.MarkerIndex("LPSI"));
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  options.gap_outliers.enabled = false;  // the moved sample stays
  const IkTrialResult ik = SolveTrial(model, BuiltinMarkerSet("plug_in_gait"), recording, options);
  ASSERT_TRUE(ik.frames[0].flagged);
  EXPECT_EQ(ik.frames[0].FlagReason(), "pelvis markers seen (3) lie on one line: it cannot be placed (missing LPSI)");
  ASSERT_EQ(ik.frames[0].flag_causes.size(), 1u);
  EXPECT_EQ(ik.frames[0].flag_causes[0].kind, IkFlagCause::Kind::kPelvisStart);
  EXPECT_FALSE(ik.frames[1].flagged) << ik.frames[1].FlagReason();
  const FlagReasonSummary why = SummarizeFlagReasons(ik);
  ASSERT_EQ(why.groups.size(), 1u);
  EXPECT_EQ(why.groups[0].Remedy(), "put a pelvis marker off the line of the others");
  EXPECT_EQ(why.num_other, 1);
}

TEST(FlagReasons, CauseKindNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({IkFlagCause::Kind::kNoMarkers, IkFlagCause::Kind::kSegmentMarkers,
                                  IkFlagCause::Kind::kPelvisStart, IkFlagCause::Kind::kSolver},
                                 IkFlagCauseKindToString, StringToIkFlagCauseKind);
  EXPECT_EQ(IkFlagCauseKindToString(IkFlagCause::Kind::kSegmentMarkers), "segment_markers");
}

TEST(FlagReasons, TheTableSaysWhyOnlyForTrialsWithFlaggedFrames) {
  const GappedTrial trial;
  const IkTrialResult ik = SolveGapped(trial);
  ConvertSummary summary;
  ConvertTrialSummary gapped;
  gapped.trial = "gapped.trc";
  gapped.ik = ik.summary;
  gapped.flag_reasons = SummarizeFlagReasons(ik);
  summary.trials.push_back(gapped);
  const std::string table = summary.Table();
  EXPECT_NE(table.find("why flagged"), std::string::npos) << table;
  EXPECT_NE(table.find("\n  " + gapped.flag_reasons.BriefReport() + "\n"), std::string::npos) << table;

  // A clean trial: no line, and no heading when no trial has a flagged frame.
  const GappedTrial clean_trial;
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  const MarkerRecording clean = test::SimulateMarkers(clean_trial.model, clean_trial.motion, "clean.trc");
  const IkTrialResult clean_ik = SolveTrial(clean_trial.model, BuiltinMarkerSet("plug_in_gait"), clean, options);
  ConvertTrialSummary clean_summary;
  clean_summary.trial = "clean.trc";
  clean_summary.ik = clean_ik.summary;
  clean_summary.flag_reasons = SummarizeFlagReasons(clean_ik);
  EXPECT_EQ(clean_summary.flag_reasons.num_flagged, 0);
  EXPECT_EQ(clean_summary.flag_reasons.BriefReport(), "");
  summary.trials.push_back(clean_summary);
  const std::string both = summary.Table();
  EXPECT_EQ(both.find("clean.trc:"), std::string::npos) << both;
  summary.trials.erase(summary.trials.begin());
  EXPECT_EQ(summary.Table().find("why flagged"), std::string::npos) << summary.Table();
  // A trial name longer than its column still stands apart from the marker set.
  summary.trials[0].trial = "PiG_Motion-FlatFoot-Full.c3d";  // 28 characters
  summary.trials[0].marker_set = "plug_in_gait";
  EXPECT_NE(summary.Table().find("\nPiG_Motion-FlatFoot-Full.c3d plug_in_gait"), std::string::npos) << summary.Table();
}

// One row of <trial>_markers.csv: the numeric columns by name.
struct MarkersCsv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int Column(const std::string& name) const {
    for (size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    return -1;
  }
};

MarkersCsv ReadMarkersCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  MarkersCsv csv;
  std::string line;
  auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream s(text);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (!text.empty() && text.back() == ',') cells.emplace_back();
    return cells;
  };
  if (std::getline(in, line)) csv.header = split(line);
  while (std::getline(in, line)) csv.rows.push_back(split(line));
  return csv;
}

// walking2.c3d: 1249 frames at 250 Hz, the subject in view for part of the trial only (SOURCES.md).
TEST(FlagReasonsReal, Walking2IsFlaggedWhereTheSubjectIsOutOfViewAndTheCsvAgrees) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::filesystem::path dir = test::TempDir("walking2");
  ConvertOptions options;
  options.out_dir = dir;
  options.write_prior = false;
  const ConvertSummary summary = RunConvert({{mocap / "opensim_core_c3d_walking2/walking2.c3d", {}}}, options);
  ASSERT_EQ(summary.trials.size(), 1u);
  const FlagReasonSummary& why = summary.trials[0].flag_reasons;
  EXPECT_EQ(summary.trials[0].marker_set, "opensim_walking2");
  EXPECT_EQ(why.num_frames, 1249);
  EXPECT_EQ(why.num_flagged, 708);
  EXPECT_EQ(summary.trials[0].ik.num_flagged, 708);
  // Measured: nothing seen before frame 206 and after 1202; markers coming into view up to 388 and
  // going out of it from 930; no marker missing in a gap.
  EXPECT_EQ(why.num_no_markers, 252);
  EXPECT_EQ(why.num_partly_in_view, 456);
  EXPECT_EQ(why.num_other, 0);
  EXPECT_EQ(why.out_of_view.frames, (Runs{{0, 388}, {930, 1248}}));
  ASSERT_EQ(why.groups.size(), 16u);
  for (const FlagReasonGroup& g : why.groups) {
    EXPECT_FALSE(g.HasGaps()) << g.Reason();
    EXPECT_NE(g.cause.kind, IkFlagCause::Kind::kSolver) << g.Reason();
  }
  EXPECT_EQ(why.groups[0].Reason(), "shank_r has 0 of the 2 markers needed");
  EXPECT_EQ(why.groups[0].num_frames, 281);
  EXPECT_EQ(why.groups[0].runs.frames, (Runs{{206, 343}, {1060, 1202}}));
  EXPECT_EQ(why.groups[1].Reason(), "foot_l has 0 of the 2 markers needed");
  EXPECT_EQ(why.groups[1].num_frames, 271);
  EXPECT_EQ(why.groups[4].Reason(), "no marker of the set seen");
  EXPECT_EQ(why.groups[4].num_frames, 252);
  EXPECT_EQ(why.groups[4].runs.frames, (Runs{{0, 205}, {1203, 1248}}));
  EXPECT_EQ(why.groups[6].Reason(), "foot_l has 1 of the 2 markers needed");
  EXPECT_EQ(why.groups[6].num_frames, 118);
  EXPECT_EQ(why.groups[6].missing.size(), 2u);  // LCAL and LMT1 missing, LMT2 seen
  const std::string line = why.BriefReport();
  EXPECT_EQ(line,
            "walking2.c3d: 708 of 1249 frames flagged: 708 out of view (252 with no marker seen, 456 partly in view; "
            "t 0.00-1.55, 3.72-4.99 s): nothing to fix; most often short: shank_r has 0 of the 2 markers needed (281 "
            "frames), foot_l has 0 of the 2 markers needed (271)");

  // The per-frame CSV: flagged exactly in the groups' frames, and every marker a group names as missing
  // in all its frames has no error there.
  const MarkersCsv csv = ReadMarkersCsv(dir / "walking2_markers.csv");
  ASSERT_EQ(csv.rows.size(), 1249u);
  const int flagged_column = csv.Column("flagged");
  ASSERT_GE(flagged_column, 0);
  std::set<int> in_groups;
  for (const FlagReasonGroup& g : why.groups) {
    for (const auto& [first, last] : g.runs.frames) {
      for (int f = first; f <= last; ++f) {
        in_groups.insert(f);
        ASSERT_EQ(csv.rows[f][flagged_column], "1") << "frame " << f << " of " << g.Reason();
        for (const FlagReasonGroup::Marker& m : g.missing) {
          if (m.frames != g.num_frames) continue;
          const int column = csv.Column(m.name + "_error");
          ASSERT_GE(column, 0) << m.name;
          EXPECT_EQ(csv.rows[f][column], "nan") << "frame " << f << ", " << m.name;
        }
      }
    }
  }
  int csv_flagged = 0;
  for (int f = 0; f < 1249; ++f) {
    const bool flagged = csv.rows[f][flagged_column] == "1";
    csv_flagged += flagged;
    EXPECT_EQ(flagged, in_groups.count(f) == 1) << "frame " << f;
  }
  EXPECT_EQ(csv_flagged, 708);

  // convert.yaml records the same.
  const YAML::Node yaml = YAML::LoadFile((dir / "convert.yaml").string());
  const YAML::Node trial = yaml["trials"][0];
  EXPECT_EQ(trial["flagged"]["frames"].as<int>(), 708);
  EXPECT_EQ(trial["flagged"]["no_marker_seen"].as<int>(), 252);
  EXPECT_EQ(trial["flagged"]["partly_in_view"].as<int>(), 456);
  EXPECT_EQ(trial["flagged"]["out_of_view"]["frame_ranges"][1][0].as<int>(), 930);
  EXPECT_NEAR(trial["flagged"]["out_of_view"]["time_ranges"][1][0].as<double>(), 3.72, 1e-9);
  ASSERT_EQ(trial["flag_reasons"].size(), 16u);
  const YAML::Node top = trial["flag_reasons"][0];
  EXPECT_EQ(top["reason"].as<std::string>(), "shank_r has 0 of the 2 markers needed");
  EXPECT_EQ(top["kind"].as<std::string>(), "segment_markers");
  EXPECT_EQ(top["segment"].as<std::string>(), "shank_r");
  EXPECT_EQ(top["markers_seen"].as<int>(), 0);
  EXPECT_EQ(top["markers_needed"].as<int>(), 2);
  EXPECT_EQ(top["frames"].as<int>(), 281);
  EXPECT_EQ(top["missing"][0]["marker"].as<std::string>(), "RTB1");
  EXPECT_EQ(top["missing"][0]["gap_frames"].as<int>(), 0);
  EXPECT_EQ(top["frame_ranges"][0][1].as<int>(), 343);
  EXPECT_EQ(top["remedy"].as<std::string>(), "not in view yet or any more: nothing to fix");
  // The table carries the line.
  EXPECT_NE(summary.Table().find("\n  " + line + "\n"), std::string::npos) << summary.Table();
}

}  // namespace
}  // namespace legtrack
