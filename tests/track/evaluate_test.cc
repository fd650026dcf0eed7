// The evaluation (track/motion_compare.h, track/evaluate.h) on motions the tests make: known offsets,
// noise, time shifts, lost frames and missing joints; files written and read back; the tool's exit
// codes; and the two Pose2Sim references of the shared data against each other.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>

#include "core/csv.h"
#include "core/opensim_storage.h"
#include "core/output_transaction.h"
#include "model/motion_io.h"
#include "tests/cli_help.h"
#include "tests/test_util.h"
#include "track/evaluate.h"
#include "track/evaluate_charts.h"
#include "track/motion_compare.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
using test::ErrorOf;
using test::OutputPath;
using test::TempDir;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr double kDeg = std::numbers::pi / 180.0;

// A smooth, non-periodic angle (radians) for joint j at time t: every joint moves, the knees most.
double Angle(int j, double t) {
  const double scale = (j == kKneeAngleR || j == kKneeAngleL) ? 1.0 : 0.3;
  const double phase = 0.7 * j;
  return scale * (0.5 + 0.3 * std::sin(2 * std::numbers::pi * 0.7 * t + phase) +
                  0.2 * std::sin(2 * std::numbers::pi * 1.9 * t + 1.0 + phase) + 0.1 * std::sin(2 * std::numbers::pi * 0.23 * t));
}

// `frames` frames at `rate` from `t0`; angle(j, t) per joint (default Angle), the pelvis walking along x.
Motion MakeMotion(int frames, double rate = 60.0, double t0 = 0.0,
                  const std::function<double(int, double)>& angle = Angle) {
  Motion m;
  m.sample_rate = rate;
  for (int i = 0; i < frames; ++i) {
    const double t = t0 + i / rate;
    LegPose pose;
    for (int j = 0; j < kNumJoints; ++j) pose.angles(j) = angle(j, t);
    pose.world_from_pelvis = Rigid3d::FromRotationVector(Eigen::Vector3d(0.02 * std::sin(t), 0.01, 0.1 * t),
                                                         Eigen::Vector3d(1.2 * t, 0.05 * std::sin(3 * t), 0.95));
    m.times.push_back(t);
    m.poses.push_back(pose);
  }
  return m;
}

ComparedMotion Compared(const Motion& m, const std::string& name) { return ComparedMotionFromMotion(m, name, "angles.csv"); }

RunEvaluation Compare(const ComparedMotion& tracked, const ComparedMotion& reference, const AlignmentOptions& options = {},
                  double threshold = 15.0) {
  return EvaluateRun("run", tracked, reference, AlignInTime(tracked, reference, options), threshold);
}

const JointEvaluation& JointOf(const RunEvaluation& run, int joint) {
  for (const JointEvaluation& je : run.joints) {
    if (je.joint == joint) return je;
  }
  ADD_FAILURE() << kJointNames[joint] << " not compared";
  return run.joints.front();
}

TEST(MotionCompare, AKnownOffsetGivesThatBiasAndNoOffsetRemovedError) {
  const Motion reference = MakeMotion(200);
  Motion tracked = reference;
  for (LegPose& p : tracked.poses) p.angles(kHipFlexionR) += 5.0 * kDeg;
  const RunEvaluation run = Compare(Compared(tracked, "t"), Compared(reference, "r"));
  const ErrorStatistics& s = JointOf(run, kHipFlexionR).degrees;
  EXPECT_EQ(s.frames, 200);
  EXPECT_NEAR(s.bias, 5.0, 1e-9);
  EXPECT_NEAR(s.rmse, 5.0, 1e-9);
  EXPECT_NEAR(s.max_abs, 5.0, 1e-9);
  EXPECT_NEAR(s.offset_removed_rmse, 0.0, 1e-6);
  EXPECT_NEAR(JointOf(run, kKneeAngleR).degrees.rmse, 0.0, 1e-9);
  EXPECT_NEAR(run.mean_rmse, 5.0 / 12.0, 1e-9);
  EXPECT_TRUE(run.pelvis);
  EXPECT_NEAR(run.pelvis_distance.rmse, 0.0, 1e-12);
  EXPECT_NEAR(run.pelvis_orientation.max_abs, 0.0, 1e-6);
  EXPECT_EQ(run.alignment.method, TimeAlignment::kTime);
  EXPECT_EQ(run.alignment.lag, 0.0);
  EXPECT_FALSE(run.loss.lost);
}

TEST(MotionCompare, ASineWithKnownNoiseGivesTheNoiseAsRmse) {
  // The knee is a sine; the tracked knee adds Gaussian noise of 2 degrees and a 1 degree bias.
  auto sine = [](int j, double t) { return j == kKneeAngleR ? 0.6 + 0.5 * std::sin(2 * std::numbers::pi * t) : 0.1; };
  const Motion reference = MakeMotion(6000, 60.0, 0.0, sine);
  Motion tracked = reference;
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 2.0 * kDeg);
  for (LegPose& p : tracked.poses) p.angles(kKneeAngleR) += noise(random) + 1.0 * kDeg;
  const ErrorStatistics s = JointOf(Compare(Compared(tracked, "t"), Compared(reference, "r")), kKneeAngleR).degrees;
  EXPECT_NEAR(s.offset_removed_rmse, 2.0, 0.05);
  EXPECT_NEAR(s.bias, 1.0, 0.06);
  EXPECT_NEAR(s.rmse, std::sqrt(5.0), 0.06);
  // The pelvis' own error: 3 cm along y in every frame.
  for (LegPose& p : tracked.poses) p.world_from_pelvis.translation.y() += 0.03;
  const RunEvaluation run = Compare(Compared(tracked, "t"), Compared(reference, "r"));
  EXPECT_NEAR(run.pelvis_distance.rmse, 0.03, 1e-12);
  EXPECT_NEAR(run.pelvis_axis[1].bias, 0.03, 1e-12);
  EXPECT_NEAR(run.pelvis_axis[0].rmse, 0.0, 1e-12);
}

TEST(MotionCompare, AKnownTimeShiftIsFoundByCrossCorrelationWithinAFrame) {
  // The reference runs 0-6 s; the tracker saw 1.2537-5.2537 s of it and stamped it from 0 s.
  const double shift = 1.2537;
  const Motion reference = MakeMotion(361);
  const Motion tracked = MakeMotion(241, 60.0, 0.0, [&](int j, double t) { return Angle(j, t + shift); });
  AlignmentOptions options;
  options.align = TimeAlignment::kXcorr;
  const Alignment a = AlignInTime(Compared(tracked, "t"), Compared(reference, "r"), options);
  EXPECT_EQ(a.method, TimeAlignment::kXcorr);
  EXPECT_NEAR(a.lag, shift, 1.0 / 60.0);
  EXPECT_NEAR(a.lag_frames, shift * 60.0, 1.0);
  EXPECT_GT(a.correlation, 0.99);
  // Sub-frame refinement: the knee errors at the found lag are small.
  const RunEvaluation run = EvaluateRun("run", Compared(tracked, "t"), Compared(reference, "r"), a, 15.0);
  EXPECT_LT(JointOf(run, kKneeAngleR).degrees.rmse, 1.0);
  // Other clocks (a tracker stamping from 1000 s): auto aligns by cross-correlation on its own.
  const Motion late = MakeMotion(241, 60.0, 1000.0, [&](int j, double t) { return Angle(j, t - 1000.0 + shift); });
  const Alignment b = AlignInTime(Compared(late, "t"), Compared(reference, "r"), {});
  EXPECT_EQ(b.method, TimeAlignment::kXcorr);
  EXPECT_NEAR(b.lag, shift - 1000.0, 1.0 / 60.0);
  EXPECT_THAT(b.reason, HasSubstr("overlap on 0%"));
  // The same clock: the lag is 0 and no end frame is lost to the sub-frame refinement.
  const Alignment same = AlignInTime(Compared(reference, "t"), Compared(reference, "r"), options);
  EXPECT_NEAR(same.lag, 0.0, 1e-9);
  EXPECT_EQ(EvaluateRun("run", Compared(reference, "t"), Compared(reference, "r"), same, 15.0).compared_frames, 361);
  // Within a lag range that holds it, the same lag.
  options.max_lag = 2.0;
  EXPECT_NEAR(AlignInTime(Compared(tracked, "t"), Compared(reference, "r"), options).lag, shift, 1.0 / 60.0);
}

TEST(MotionCompare, LossOfTrackIsFoundAtTheFirstFrameAKneeIsOffByMoreThanTheThreshold) {
  Motion reference = MakeMotion(120);
  reference.first_frame = 10;
  Motion tracked = reference;
  for (int i = 40; i < 60; ++i) tracked.poses[i].angles(kKneeAngleL) += 20.0 * kDeg;
  tracked.poses[70].angles(kKneeAngleR) -= 16.0 * kDeg;
  tracked.poses[80].angles(kKneeAngleR) += 14.0 * kDeg;  // under the threshold
  tracked.poses[90].angles(kHipFlexionR) += 30.0 * kDeg;  // not a knee
  const RunEvaluation run = Compare(Compared(tracked, "t"), Compared(reference, "r"));
  EXPECT_TRUE(run.loss.lost);
  EXPECT_EQ(run.loss.first_frame, 50);
  EXPECT_NEAR(run.loss.first_time, 40.0 / 60.0, 1e-12);
  EXPECT_EQ(run.loss.frames_over, 21);
  EXPECT_THAT(run.loss.ranges, ElementsAre(std::pair(50, 69), std::pair(80, 80)));
  // A wider threshold finds none.
  EXPECT_FALSE(Compare(Compared(tracked, "t"), Compared(reference, "r"), {}, 25.0).loss.lost);
}

// A .mot the way a foreign OpenSim IK writes it: no legtrack header, degrees, OpenSim's names, a
// knee negative in flexion (gait2354) when `negative_knee`, subtalar locked at 0, pelvis absent.
fs::path WriteForeignMot(const fs::path& path, const Motion& m, bool negative_knee) {
  std::vector<std::string> labels = {"time"};
  for (int j = 0; j < kNumJoints; ++j) labels.emplace_back(kJointNames[j]);
  labels.emplace_back("mtp_angle_r");
  std::vector<std::vector<double>> rows;
  for (size_t i = 0; i < m.NumFrames(); ++i) {
    std::vector<double> row = {m.times[i]};
    for (int j = 0; j < kNumJoints; ++j) {
      double v = m.poses[i].angles(j) / kDeg;
      if (negative_knee && (j == kKneeAngleR || j == kKneeAngleL)) v = -v;
      if (j == kSubtalarAngleR || j == kSubtalarAngleL) v = 0.0;
      row.push_back(v);
    }
    row.push_back(3.0);
    rows.push_back(row);
  }
  WriteOpenSimMotion(path, "Coordinates", labels, rows, true, "Units are S.I. units (second, meters, Newtons, ...)");
  return path;
}

TEST(MotionCompare, JointsMissingOrLockedInTheReferenceAreListedAndTheRestCompared) {
  const fs::path dir = TempDir("mot");
  const Motion truth = MakeMotion(150);
  const ComparedMotion reference = ReadComparedMotion(WriteForeignMot(dir / "ik.mot", truth, true));
  EXPECT_EQ(reference.format, "OpenSim .mot, knee sign as gait2354 (guessed from the median knee angle)");
  EXPECT_TRUE(reference.locked[kSubtalarAngleR]);
  EXPECT_FALSE(reference.present[kSubtalarAngleR]);
  EXPECT_FALSE(reference.HasPelvis());
  const RunEvaluation run = Compare(Compared(truth, "t"), reference);
  EXPECT_THAT(run.missing_in_reference, ElementsAre("subtalar_angle_r", "subtalar_angle_l"));
  EXPECT_TRUE(run.missing_in_tracked.empty());
  EXPECT_EQ(run.joints.size(), 10u);
  EXPECT_FALSE(run.pelvis);
  // The knee's sign came through the model table: the knees agree.
  EXPECT_NEAR(JointOf(run, kKneeAngleL).degrees.max_abs, 0.0, 1e-9);
  // The other way round, the tracked run lacks them.
  const RunEvaluation back = Compare(reference, Compared(truth, "r"));
  EXPECT_THAT(back.missing_in_tracked, ElementsAre("subtalar_angle_r", "subtalar_angle_l"));
}

TEST(MotionCompare, BadPairsAreInputErrorsNamingBothFiles) {
  const Motion m = MakeMotion(120);
  // No overlap in time, aligned by timestamps.
  AlignmentOptions by_time;
  by_time.align = TimeAlignment::kTime;
  const Motion later = MakeMotion(120, 60.0, 100.0);
  EXPECT_THAT(ErrorOf([&] { Compare(Compared(later, "late.csv"), Compared(m, "ref.csv"), by_time); }),
              AllOf(HasSubstr("late.csv against ref.csv"), HasSubstr("no overlapping time"), HasSubstr("100-101.98")));
  // A lag range longer than the data (2 s each).
  AlignmentOptions wide;
  wide.align = TimeAlignment::kXcorr;
  wide.max_lag = 2.5;
  EXPECT_THAT(ErrorOf([&] { AlignInTime(Compared(m, "t.csv"), Compared(m, "r.csv"), wide); }),
              AllOf(HasSubstr("max_lag = 2.5 s is not shorter than the data"), HasSubstr("1.983")));
  // No joint in common: a reference with only the subtalar, locked.
  ComparedMotion only_subtalar = Compared(m, "sub.mot");
  only_subtalar.present.fill(false);
  only_subtalar.locked[kSubtalarAngleR] = true;
  ComparedMotion knees_only = Compared(m, "knees.csv");
  knees_only.present.fill(false);
  knees_only.present[kKneeAngleR] = true;
  EXPECT_THAT(ErrorOf([&] { Compare(knees_only, only_subtalar, by_time); }),
              AllOf(HasSubstr("knees.csv against sub.mot"), HasSubstr("no joint in common (tracked: knee_angle_r; reference: none)")));
  // xcorr without a knee in the reference.
  ComparedMotion hips = Compared(m, "hips.mot");
  hips.present.fill(false);
  hips.present[kHipFlexionR] = true;
  AlignmentOptions xcorr;
  xcorr.align = TimeAlignment::kXcorr;
  EXPECT_THAT(ErrorOf([&] { AlignInTime(Compared(m, "t.csv"), hips, xcorr); }),
              HasSubstr("needs a knee angle in both"));
  EXPECT_THAT(ErrorOf([&] { ReadComparedMotion(TempDir("none") / "missing.mot"); }),
              AllOf(HasSubstr("missing.mot"), HasSubstr("no such file")));
}

// ---- Files: Evaluate over folders written by the tests ------------------------------------------

EvaluateRequest RequestFor(const fs::path& tracked_dir, const fs::path& reference, const fs::path& out) {
  EvaluateRequest request;
  request.tracked.push_back({"prior", tracked_dir});
  request.reference = reference;
  request.out_dir = out;
  return request;
}

// The tracker's loss detector against the reference: a run whose right knee is 20 deg off from frame
// 100 on, flagged lost by its diagnostics from frame 105 on and at frames 10-11 (false alarms).
TEST(Evaluate, TheTrackersLossDetectorIsScoredAgainstTheLossTheReferenceShows) {
  const fs::path dir = TempDir("detector");
  const Motion truth = MakeMotion(180);
  WriteMotionMot(dir / "truth.mot", truth);
  Motion tracked = truth;
  for (size_t i = 100; i < tracked.NumFrames(); ++i) tracked.poses[i].angles(kKneeAngleR) += 20.0 * kDeg;
  fs::create_directories(dir / "track");
  WriteMotionCsv(dir / "track/angles.csv", tracked);
  std::string diagnostics = "frame,confidence,lost\n";
  for (int i = 0; i < 180; ++i) {
    diagnostics += std::to_string(i) + ",0.5," + ((i >= 105 || i == 10 || i == 11) ? "1" : "0") + "\n";
  }
  test::WriteBytes(dir / "track/diagnostics.csv", diagnostics);
  const fs::path out = OutputPath("eval");
  const EvaluationSummary summary = Evaluate(RequestFor(dir / "track", dir / "truth.mot", out));
  ASSERT_EQ(summary.detector.size(), 1u);
  ASSERT_TRUE(summary.detector[0]);
  const DetectorAgreement& d = *summary.detector[0];
  EXPECT_EQ(d.compared, 180);
  EXPECT_EQ(d.reference_lost, 80);
  EXPECT_EQ(d.flagged, 77);
  EXPECT_EQ(d.hits, 75);
  EXPECT_EQ(d.misses, 5);
  EXPECT_EQ(d.false_alarms, 2);
  EXPECT_EQ(d.first_flagged, 10);
  EXPECT_EQ(d.first_lost, 100);
  EXPECT_THAT(test::ReadBytes(out / "evaluation.md"),
              HasSubstr("the tracker's loss detector: flagged 77 frames of 180 (first 10); of the 80 frames lost "
                        "against the reference (first 100) 75 flagged, 5 missed; 2 false alarms"));
  EXPECT_THAT(test::ReadBytes(out / "evaluation.yaml"), HasSubstr("false_alarms: 2"));
  // Without a `lost` column there is nothing to score.
  test::WriteBytes(dir / "track/diagnostics.csv", "frame,confidence\n0,0.5\n");
  EXPECT_FALSE(Evaluate(RequestFor(dir / "track", dir / "truth.mot", OutputPath("eval2"))).detector[0]);
}

TEST(Evaluate, RoundTripThroughTheFilesOfTheTrackerAndLegtracksMot) {
  const fs::path dir = TempDir("files");
  const Motion truth = MakeMotion(180);
  WriteMotionMot(dir / "truth.mot", truth);  // legtrack's own .mot, with the pelvis
  Motion tracked = truth;
  for (LegPose& p : tracked.poses) {
    p.angles(kAnkleAngleL) -= 3.0 * kDeg;
    p.world_from_pelvis.translation.x() += 0.01;
  }
  fs::create_directories(dir / "track");
  WriteMotionCsv(dir / "track/angles.csv", tracked);
  test::WriteBytes(dir / "track/diagnostics.csv",
                   "frame,time,iterations,\"cameras_used\",confidence,outliers\n0,0,3,\"cam0,cam1\",0.9,2\n"
                   "1,0.0167,4,cam0,0.5,1\n2,0.033,3,cam1,0.7,0\n");
  const fs::path out = OutputPath("eval");
  const EvaluationSummary summary = Evaluate(RequestFor(dir / "track", dir / "truth.mot", out));
  ASSERT_EQ(summary.runs.size(), 1u);
  const RunEvaluation& run = summary.runs[0];
  EXPECT_EQ(summary.reference_format, "legtrack .mot");
  EXPECT_EQ(run.joints.size(), 12u);
  EXPECT_NEAR(JointOf(run, kAnkleAngleL).degrees.bias, -3.0, 1e-9);
  EXPECT_NEAR(JointOf(run, kKneeAngleR).degrees.max_abs, 0.0, 1e-9);
  EXPECT_NEAR(run.pelvis_axis[0].bias, 0.01, 1e-9);
  EXPECT_NEAR(run.pelvis_orientation.max_abs, 0.0, 1e-6);
  ASSERT_TRUE(summary.diagnostics[0]);
  EXPECT_EQ(summary.diagnostics[0]->rows, 3);
  EXPECT_NEAR(summary.diagnostics[0]->mean_confidence, 0.7, 1e-12);
  EXPECT_EQ(summary.diagnostics[0]->min_confidence_frame, 1);
  // The files, and only the folder (no pictures without a drawer).
  for (const char* name : {"evaluation.md", "evaluation.csv", "errors_prior.csv", "evaluation.yaml"}) {
    EXPECT_TRUE(fs::is_regular_file(out / name)) << name;
  }
  EXPECT_FALSE(fs::exists(out / "knees.png"));
  EXPECT_FALSE(fs::exists(fs::path(out.string() + ".partial")));
  const std::string md = test::ReadBytes(out / "evaluation.md");
  EXPECT_THAT(md, HasSubstr("| ankle_angle_l | 3.00 | 3.00 | -3.00 | 0.00 |"));
  EXPECT_THAT(md, HasSubstr("| position x (cm) | 1.00 | 1.00 | 1.00 | 0.00 |"));
  EXPECT_THAT(md, HasSubstr("mean confidence 0.700 (lowest 0.500 at frame 1)"));
  const std::string csv = test::ReadBytes(out / "evaluation.csv");
  EXPECT_THAT(csv, HasSubstr("run,quantity,unit,frames,rmse,max_abs,bias,offset_removed_rmse\n"));
  EXPECT_THAT(csv, HasSubstr("prior,pelvis_tx,m,180,"));
  const CsvTable errors = ReadNumericCsv(out / "errors_prior.csv");
  ASSERT_EQ(errors.NumRows(), 180u);
  EXPECT_NEAR(errors.rows[17][errors.RequireColumn("ankle_angle_l_error_deg")], -3.0, 1e-9);
  EXPECT_NEAR(errors.rows[17][errors.RequireColumn("pelvis_distance_m")], 0.01, 1e-9);
  const std::string yaml = test::ReadBytes(out / "evaluation.yaml");
  EXPECT_THAT(yaml, HasSubstr("program: legtrack"));
  EXPECT_THAT(yaml, HasSubstr("loss_threshold: 15"));
  // A rerun replaces the earlier evaluation's folder.
  EXPECT_NO_THROW(Evaluate(RequestFor(dir / "track", dir / "truth.mot", out)));
}

TEST(Evaluate, SeveralLabelledRunsAreComparedWithOneReferenceAndDrawn) {
  const fs::path dir = TempDir("runs");
  const Motion truth = MakeMotion(120);
  WriteMotionCsv(dir / "truth.csv", truth);
  Motion lost = truth;
  for (int i = 60; i < 120; ++i) lost.poses[i].angles(kKneeAngleR) += 40.0 * kDeg;
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  WriteMotionCsv(dir / "a/angles.csv", truth);
  WriteMotionCsv(dir / "b/angles.csv", lost);
  EvaluateRequest request = RequestFor(dir / "a", dir / "truth.csv", OutputPath("eval"));
  request.tracked.push_back(ParseTrackedRun("no_prior=" + (dir / "b").string()));
  std::vector<LineChart> charts;
  request.draw_charts = [&](const std::vector<ChartPicture>& pictures) {  // a stand-in for legtrack-plot
    for (const ChartPicture& p : pictures) {
      charts.push_back(p.chart);
      WriteLineChartYaml(ChartSpecPath(p.png), p.chart);
      test::WriteBytes(p.png, "png");
    }
    return true;
  };
  const EvaluationSummary summary = Evaluate(request);
  ASSERT_EQ(summary.runs.size(), 2u);
  EXPECT_FALSE(summary.runs[0].loss.lost);
  EXPECT_EQ(summary.runs[1].loss.first_frame, 60);
  EXPECT_THAT(summary.files, ::testing::IsSupersetOf({"knees.png", "errors_prior.png", "errors_no_prior.png",
                                                       "errors_no_prior.csv", "knees.chart.yaml",
                                                       "errors_prior.chart.yaml", "errors_no_prior.chart.yaml"}));
  ASSERT_EQ(charts.size(), 3u);
  // Figure 5: both knees, the reference and each run with its legend label.
  ASSERT_EQ(charts[0].panels.size(), 2u);
  ASSERT_EQ(charts[0].panels[0].series.size(), 3u);
  EXPECT_EQ(charts[0].panels[0].series[0].label, "reference");
  EXPECT_EQ(charts[0].panels[0].series[1].label, "prior");
  EXPECT_EQ(charts[0].panels[1].series[2].label, "no_prior");
  EXPECT_NE(charts[0].panels[0].series[1].colour, charts[0].panels[0].series[2].colour);
  // The lost run's error chart shades its lost frames; 12 joints and the pelvis' two panels.
  EXPECT_EQ(charts[2].panels.size(), 14u);
  EXPECT_EQ(charts[2].panels[6].shaded.size(), 1u);
  // Beside each picture its chart's spec, the same chart.
  const LineChart kept = ReadLineChartYaml(request.out_dir / "errors_no_prior.chart.yaml");
  ASSERT_EQ(kept.panels.size(), 14u);
  EXPECT_EQ(kept.panels[6].shaded.size(), 1u);
  EXPECT_EQ(kept.panels[6].series[0].y, charts[2].panels[6].series[0].y);
  const std::string md = test::ReadBytes(request.out_dir / "evaluation.md");
  EXPECT_THAT(md, HasSubstr("## All runs: RMSE (deg)"));
  EXPECT_THAT(md, HasSubstr("| **mean** |"));
  EXPECT_THAT(md, HasSubstr("loss of track: at frame 60 (1.000 s; a knee off by more than 15 deg), 60 frames over: 60-119"));
}

TEST(Evaluate, BadRequestsAreInputErrorsAndWriteNothing) {
  const fs::path dir = TempDir("bad");
  const Motion truth = MakeMotion(60);
  WriteMotionCsv(dir / "truth.csv", truth);
  fs::create_directories(dir / "empty_run");
  const fs::path out = OutputPath("eval");
  EXPECT_THAT(ErrorOf([&] { Evaluate(RequestFor(dir / "empty_run", dir / "truth.csv", out)); }),
              AllOf(HasSubstr("empty_run (--tracked prior)"), HasSubstr("no angles.csv")));
  EXPECT_THAT(ErrorOf([&] { Evaluate(RequestFor(dir / "truth.csv", dir / "nothing.mot", out)); }),
              AllOf(HasSubstr("nothing.mot"), HasSubstr("no such file")));
  EXPECT_THAT(ErrorOf([&] { Evaluate(RequestFor(dir / "gone", dir / "truth.csv", out)); }),
              HasSubstr("gone (--tracked prior): no such folder or file"));
  EvaluateRequest twice = RequestFor(dir / "truth.csv", dir / "truth.csv", out);
  twice.tracked.push_back({"prior", dir / "truth.csv"});
  EXPECT_THAT(ErrorOf([&] { Evaluate(twice); }), HasSubstr("the label 'prior' is used twice"));
  EvaluateRequest bad_label = RequestFor(dir / "truth.csv", dir / "truth.csv", out);
  bad_label.tracked[0].label = "a b";
  EXPECT_THAT(ErrorOf([&] { Evaluate(bad_label); }), HasSubstr("is not a file-name part"));
  EvaluateRequest bad_option = RequestFor(dir / "truth.csv", dir / "truth.csv", out);
  bad_option.options.loss_threshold = -1;
  EXPECT_THAT(ErrorOf([&] { Evaluate(bad_option); }), HasSubstr("EvaluateOptions.loss_threshold = -1: expected degrees"));
  bad_option.options = {};
  bad_option.options.source_model = "gait9999";
  EXPECT_THAT(ErrorOf([&] { Evaluate(bad_option); }), HasSubstr("EvaluateOptions.source_model = 'gait9999'"));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(fs::path(out.string() + ".partial")));
  // A folder of the user's, or of another stage, is never written into.
  fs::create_directories(dir / "mine");
  test::WriteBytes(dir / "mine/notes.txt", "keep");
  EXPECT_THAT(ErrorOf([&] { Evaluate(RequestFor(dir / "truth.csv", dir / "truth.csv", dir / "mine")); }),
              HasSubstr("holds files this program did not write"));
  fs::create_directories(dir / "session");
  test::WriteBytes(dir / "session" / kOutputFolderMarker, "written by legtrack-simulate (legtrack 0.1.0)\n");
  EXPECT_THAT(ErrorOf([&] { Evaluate(RequestFor(dir / "truth.csv", dir / "truth.csv", dir / "session")); }),
              HasSubstr("another legtrack stage's output"));
  EXPECT_EQ(test::ReadBytes(dir / "mine/notes.txt"), "keep");
}

TEST(Evaluate, TrackedArgumentsTakeALabelOrTheirName) {
  const fs::path dir = TempDir("args");
  fs::create_directories(dir / "run_7");
  EXPECT_EQ(ParseTrackedRun((dir / "run_7").string()).label, "run_7");
  EXPECT_EQ(ParseTrackedRun((dir / "run_7").string() + "/").label, "run_7");
  EXPECT_EQ(ParseTrackedRun("x/y/trial_ik.mot").label, "trial_ik");
  const TrackedRun labelled = ParseTrackedRun("no_prior=" + (dir / "run_7").string());
  EXPECT_EQ(labelled.label, "no_prior");
  EXPECT_EQ(labelled.path, dir / "run_7");
  fs::create_directories(dir / "a=b");
  EXPECT_EQ(ParseTrackedRun((dir / "a=b").string()).path, dir / "a=b");
}

TEST(Evaluate, DiagnosticsWithAMalformedNeededCellAreAnInputErrorNamingTheLine) {
  const fs::path dir = TempDir("diag");
  test::WriteBytes(dir / "diagnostics.csv", "frame,confidence,cameras_used\n0,0.9,a\n1,x,b\n");
  EXPECT_THAT(ErrorOf([&] { ReadTrackerDiagnostics(dir / "diagnostics.csv"); }),
              HasSubstr("diagnostics.csv line 3, column 'confidence': 'x' is not a number"));
  test::WriteBytes(dir / "diagnostics.csv", "frame,iterations\n0,3\n");
  const TrackerDiagnostics d = ReadTrackerDiagnostics(dir / "diagnostics.csv");
  EXPECT_EQ(d.rows, 1);
  EXPECT_FALSE(d.has_confidence);
}

TEST(Evaluate, AFullDiskLeavesNoOutputFolder) {
  const fs::path in = TempDir("in");
  WriteMotionCsv(in / "truth.csv", MakeMotion(3000));
  // Errors at full precision: errors_<label>.csv alone is over 600 KB.
  WriteMotionCsv(in / "tracked.csv", MakeMotion(3000, 60.0, 0.0, [](int j, double t) { return Angle(j, t + 0.01); }));
  const fs::path dir = TempDir("full");
  const int code = test::RunWithSmallFilesystem(dir, 256 * 1024, /*read_only=*/false, [&] {
    const std::string error = ErrorOf([&] { Evaluate(RequestFor(in / "tracked.csv", in / "truth.csv", dir / "eval")); });
    if (error == "(no error)") return 1;
    return fs::is_empty(dir) ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: no error, 2: something was left";
}

// ---- The tool ---------------------------------------------------------------------------------------

TEST(EvaluateTool, HelpDescribesEveryOption) {
  const fs::path dir = TempDir("help");
  const std::string help = test::ToolStdout("legtrack-evaluate", "--help", dir);
  ASSERT_THAT(help, HasSubstr("--tracked"));
  for (const char* flag : {"--reference", "--out", "--align", "--max-lag", "--min-overlap", "--loss-threshold",
                           "--source-model", "--config", "--no-pictures"}) {
    EXPECT_THAT(help, HasSubstr(flag));
  }
  EXPECT_EQ(test::OptionsWithoutDescription(help), std::vector<std::string>{}) << help;
}

TEST(EvaluateTool, OptionsComeFromAConfigFileAndTheFlagsOverrideIt) {
  const fs::path dir = TempDir("config");
  WriteMotionCsv(dir / "truth.csv", MakeMotion(120));
  test::WriteBytes(dir / "options.yaml", "options:\n  loss_threshold: 3\n  align: xcorr\n");
  const fs::path out = OutputPath("eval");
  const std::string args = "--config " + (dir / "options.yaml").string() + " --align time --tracked " +
                           (dir / "truth.csv").string() + " --reference " + (dir / "truth.csv").string() + " --out " +
                           out.string() + " --no-pictures --quiet";
  ASSERT_EQ(test::RunTool("legtrack-evaluate", args, dir / "stderr.txt"), 0) << test::ReadBytes(dir / "stderr.txt");
  const std::string yaml = test::ReadBytes(out / "evaluation.yaml");
  EXPECT_THAT(yaml, HasSubstr("loss_threshold: 3"));
  EXPECT_THAT(yaml, HasSubstr("align: time"));
  EXPECT_FALSE(fs::exists(out / "knees.png"));
}

TEST(EvaluateTool, RunsAndWritesTheReportTablesAndPictures) {
  const fs::path dir = TempDir("tool");
  const Motion truth = MakeMotion(120);
  WriteMotionCsv(dir / "truth.csv", truth);
  fs::create_directories(dir / "track");
  Motion tracked = truth;
  for (LegPose& p : tracked.poses) p.angles(kKneeAngleL) += 2.0 * kDeg;
  WriteMotionCsv(dir / "track/angles.csv", tracked);
  const fs::path out = OutputPath("eval");
  const std::string args = "--tracked prior=" + (dir / "track").string() + " --tracked truth=" +
                           (dir / "truth.csv").string() + " --reference " + (dir / "truth.csv").string() +
                           " --align time --out " + out.string() + " --quiet";
  ASSERT_EQ(test::RunTool("legtrack-evaluate", args, dir / "stderr.txt"), 0) << test::ReadBytes(dir / "stderr.txt");
  for (const char* name : {"evaluation.md", "evaluation.csv", "errors_prior.csv", "errors_truth.csv", "knees.png",
                           "errors_prior.png", "errors_truth.png", "evaluation.yaml"}) {
    EXPECT_TRUE(fs::is_regular_file(out / name)) << name;
  }
  // The pictures legtrack-plot drew (a PNG of the chart's width: its IHDR chunk), and beside each the
  // chart it draws.
  const std::string png = test::ReadBytes(out / "knees.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(0, 8), "\x89PNG\r\n\x1a\n");
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  auto big_endian = [&](size_t at) {
    return (static_cast<unsigned char>(png[at]) << 24) | (static_cast<unsigned char>(png[at + 1]) << 16) |
           (static_cast<unsigned char>(png[at + 2]) << 8) | static_cast<unsigned char>(png[at + 3]);
  };
  EXPECT_EQ(big_endian(16), 1200);  // width
  EXPECT_GT(big_endian(20), 2 * 300);  // height: two panels of 300 px, the title and the legend
  EXPECT_EQ(png.substr(png.size() - 8, 4), "IEND");
  const LineChart knees = ReadLineChartYaml(out / "knees.chart.yaml");
  ASSERT_EQ(knees.panels.size(), 2u);
  ASSERT_EQ(knees.panels[1].series.size(), 3u);
  EXPECT_EQ(knees.panels[1].series[0].label, "reference");
  EXPECT_EQ(knees.panels[1].series[1].label, "prior");
  EXPECT_EQ(knees.panels[1].series[2].label, "truth");
  ASSERT_EQ(knees.panels[1].series[1].y.size(), 120u);
  EXPECT_NEAR(knees.panels[1].series[1].y[50] - knees.panels[1].series[2].y[50], 2.0, 1e-9);  // the 2 deg offset
  for (const char* name : {"knees.chart.yaml", "errors_prior.chart.yaml", "errors_truth.chart.yaml"}) {
    EXPECT_TRUE(fs::is_regular_file(out / name)) << name;
  }
  EXPECT_THAT(test::ReadBytes(out / "evaluation.md"), HasSubstr("| knee_angle_l | 2.00 | 2.00 | 2.00 | 0.00 |"));
  EXPECT_THAT(test::ReadBytes(out / "evaluation.yaml"), HasSubstr("align: time"));
}

// Pictures are secondary outputs: without a plotter that runs the evaluation still succeeds, writes
// every chart's spec where its picture would be, and warns once what to install.
TEST(EvaluateTool, WithoutAPlotterTheSpecsAreWrittenAndOneWarningSaysWhatToInstall) {
  const fs::path dir = TempDir("tool_no_plotter");
  const Motion truth = MakeMotion(60);
  WriteMotionCsv(dir / "truth.csv", truth);
  const fs::path out = OutputPath("eval");
  setenv("LEGTRACK_PLOT", (dir / "no-such-legtrack-plot").c_str(), 1);
  const std::string args = "--tracked a=" + (dir / "truth.csv").string() + " --tracked b=" +
                           (dir / "truth.csv").string() + " --reference " + (dir / "truth.csv").string() +
                           " --align time --out " + out.string() + " --quiet";
  const int code = test::RunTool("legtrack-evaluate", args, dir / "stderr.txt");
  unsetenv("LEGTRACK_PLOT");
  const std::string err = test::ReadBytes(dir / "stderr.txt");
  ASSERT_EQ(code, 0) << err;
  for (const char* name : {"knees.chart.yaml", "errors_a.chart.yaml", "errors_b.chart.yaml", "evaluation.md"}) {
    EXPECT_TRUE(fs::is_regular_file(out / name)) << name;
  }
  for (const char* name : {"knees.png", "errors_a.png", "errors_b.png"}) EXPECT_FALSE(fs::exists(out / name)) << name;
  EXPECT_THAT(err, HasSubstr("the pictures are not drawn"));
  EXPECT_THAT(err, HasSubstr("python3-matplotlib"));
  EXPECT_EQ(err.find("the pictures are not drawn"), err.rfind("the pictures are not drawn"));  // once
  EXPECT_EQ(ReadLineChartYaml(out / "knees.chart.yaml").panels.size(), 2u);
}

TEST(EvaluateTool, BadInputExitsWithTwoAndWritesNothing) {
  const fs::path dir = TempDir("tool_bad");
  WriteMotionCsv(dir / "truth.csv", MakeMotion(60));
  WriteMotionCsv(dir / "later.csv", MakeMotion(60, 60.0, 50.0));
  const fs::path out = OutputPath("eval");
  const std::string base = " --reference " + (dir / "truth.csv").string() + " --out " + out.string();
  EXPECT_EQ(test::RunTool("legtrack-evaluate", "--tracked " + (dir / "nothing").string() + base, dir / "e1.txt"), 2);
  EXPECT_THAT(test::ReadBytes(dir / "e1.txt"), HasSubstr("no such folder or file"));
  EXPECT_EQ(test::RunTool("legtrack-evaluate", "--tracked " + (dir / "later.csv").string() + " --align time" + base,
                          dir / "e2.txt"),
            2);
  EXPECT_THAT(test::ReadBytes(dir / "e2.txt"), HasSubstr("no overlapping time"));
  EXPECT_EQ(test::RunTool("legtrack-evaluate", "--tracked " + (dir / "truth.csv").string() + " --align sideways" + base,
                          dir / "e3.txt"),
            2);
  EXPECT_THAT(test::ReadBytes(dir / "e3.txt"), HasSubstr("unknown time alignment 'sideways'"));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(fs::path(out.string() + ".partial")));
}

// ---- Real data ------------------------------------------------------------------------------------

TEST(Evaluate, ThePose2SimReferencesDisagreeAsTheirSourcesSay) {
  test::ExpectLabel({"real_data"}, "reads the shared data");
  const auto data = SharedDataDir();
  const fs::path folder = data ? *data / "video/pose2sim_balancing/reference/opensim" : fs::path();
  if (!data || !fs::is_directory(folder)) GTEST_SKIP() << "shared data not found: " << folder;
  EvaluateRequest request;
  request.tracked.push_back({"body25b", folder / "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_body25b.mot"});
  request.reference = folder / "S00_P00_T01_BalancingTrial_filt_butterworth_0-100_LSTM.mot";
  request.out_dir = OutputPath("eval");
  const EvaluationSummary summary = Evaluate(request);
  const RunEvaluation& run = summary.runs[0];
  EXPECT_EQ(run.compared_frames, 100);
  EXPECT_EQ(run.alignment.method, TimeAlignment::kTime);
  EXPECT_EQ(run.joints.size(), 12u);
  EXPECT_TRUE(run.pelvis);
  // SOURCES.md: offset removed, right / left.
  const std::pair<int, double> expected[] = {
      {kHipFlexionR, 2.5}, {kHipFlexionL, 3.5}, {kKneeAngleR, 3.9}, {kKneeAngleL, 1.8},
      {kAnkleAngleR, 6.0}, {kAnkleAngleL, 5.0}, {kHipRotationR, 6.3}, {kHipRotationL, 5.8}};
  for (const auto& [joint, degrees] : expected) {
    EXPECT_NEAR(JointOf(run, joint).degrees.offset_removed_rmse, degrees, 0.3) << kJointNames[joint];
  }
  // "RMSE 6-7 degrees on hip and knee flexion".
  EXPECT_GT(JointOf(run, kHipFlexionR).degrees.rmse, 5.5);
  std::cout << EvaluationMarkdown(summary);
}

}  // namespace
}  // namespace legtrack
