// Bad input to legtrack-convert: references, the command line, a model or trial of another marker set,
// other labs' files (locked coordinates, units, no frame solved) and outputs; a clear InputError, nothing written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <regex>

#include <yaml-cpp/yaml.h>

#include "capture/convert.h"
#include "capture/convert_charts.h"
#include "capture/osim_model.h"
#include "capture/inverse_kinematics.h"
#include "capture/recording_io.h"
#include "capture/marker_filter.h"
#include "capture/marker_outliers.h"
#include "capture/marker_set.h"
#include "capture/scaling.h"
#include "capture/trc.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/hash.h"
#include "core/opensim_storage.h"
#include "core/rigid.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "model/model_generator.h"
#include "model/model_io.h"
#include "model/motion.h"
#include "model/motion_io.h"
#include "prior/training_set.h"
#include "tests/capture/convert_test_helpers.h"
#include "tests/capture/simulated_trials.h"
#include "tests/cli_help.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using test::ErrorOf;
using test::TempDir;
using test::NoiseFreeMotion;
using test::SimulateMarkers;
using test::kDeg;

TEST(ConvertBadInput, BadReferencesNameTheFileAndNothingIsWritten) {
  const auto dir = TempDir("convert_bad_reference");
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, motion));
  ConvertOptions options;
  options.out_dir = dir / "out";
  auto error_of = [&](const std::filesystem::path& reference) {
    return ErrorOf([&] { RunConvert({{dir / "walk.trc", {}, reference}}, options); });
  };
  const std::string missing = error_of(dir / "no_such.mot");
  EXPECT_NE(missing.find("no_such.mot"), std::string::npos) << missing;
  // Not our joints: e.g. a marker or muscle file.
  WriteOpenSimMotion(dir / "other.mot", "Coordinates", {"time", "elbow_flex_r", "pelvis_tx"},
                     {{0.0, 1.0, 2.0}, {0.01, 1.0, 2.0}}, true);
  const std::string other = error_of(dir / "other.mot");
  EXPECT_NE(other.find("other.mot"), std::string::npos) << other;
  EXPECT_NE(other.find("none of the joint columns"), std::string::npos) << other;
  EXPECT_NE(other.find("hip_flexion_r"), std::string::npos) << other;  // what was expected
  EXPECT_NE(other.find("elbow_flex_r"), std::string::npos) << other;   // what it has
  EXPECT_NE(other.find("inverse kinematics output"), std::string::npos) << other;  // what to do
  // Another trial's time.
  WriteOpenSimMotion(dir / "late.mot", "Coordinates", {"time", "knee_angle_r"}, {{100.0, 10.0}, {100.01, 11.0}}, true);
  const std::string late = error_of(dir / "late.mot");
  EXPECT_NE(late.find("late.mot"), std::string::npos) << late;
  EXPECT_NE(late.find("falls within an unflagged frame"), std::string::npos) << late;
  // Time running backwards: the line and both times.
  WriteOpenSimMotion(dir / "backwards.mot", "Coordinates", {"time", "knee_angle_r"}, {{0.0, 10.0}, {0.5, 11.0}, {0.25, 12.0}},
                     true);
  const std::string backwards = error_of(dir / "backwards.mot");
  EXPECT_NE(backwards.find("backwards.mot line "), std::string::npos) << backwards;
  EXPECT_NE(backwards.find(": time 0.25 s does not follow the time 0.5 s of line "), std::string::npos) << backwards;
  EXPECT_NE(backwards.find("(running backwards)"), std::string::npos) << backwards;
  // No time column.
  WriteOpenSimMotion(dir / "untimed.mot", "Coordinates", {"frame", "knee_angle_r"}, {{0.0, 10.0}}, true);
  const std::string untimed = error_of(dir / "untimed.mot");
  EXPECT_NE(untimed.find("untimed.mot: no 'time' column"), std::string::npos) << untimed;
  // An unknown knee-sign model.
  WriteMotionMot(dir / "truth.mot", motion);
  options.reference_model = "gait9999";
  const std::string model_error = error_of(dir / "truth.mot");
  EXPECT_NE(model_error.find("--reference-model"), std::string::npos) << model_error;
  EXPECT_NE(model_error.find("gait9999"), std::string::npos) << model_error;
  EXPECT_NE(model_error.find("gait2354"), std::string::npos) << model_error;  // the known ones
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// The command line: --reference once per trial, in order; another count is an error (exit 2,
// nothing written).
TEST(ConvertBadInput, ReferenceCountOtherThanTheTrialsIsRejectedByTheCommandLine) {
  const auto dir = TempDir("convert_reference_count");
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, motion));
  WriteTrc(dir / "walk2.trc", SimulateMarkers(model, motion));
  WriteMotionMot(dir / "truth.mot", motion);
  const std::string trials = (dir / "walk.trc").string() + " " + (dir / "walk2.trc").string();
  const std::string reference = " --reference " + (dir / "truth.mot").string();
  const int code =
      test::RunTool("legtrack-convert", "--quiet --out " + (dir / "out").string() + reference + " " + trials,
                    dir / "stderr.txt");
  if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
  EXPECT_EQ(code, kExitInputError);
  const std::string stderr_text = test::ReadBytes(dir / "stderr.txt");
  EXPECT_NE(stderr_text.find("--reference: given 1 time for 2 trials"), std::string::npos) << stderr_text;
  EXPECT_NE(stderr_text.find("once per trial"), std::string::npos) << stderr_text;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  // Once per trial: both compared, pictures and tables written.
  ASSERT_EQ(test::RunTool("legtrack-convert",
                          "--quiet --no-prior --cutoff 0 --out " + (dir / "out").string() + reference + reference + " " +
                              trials + " > " + (dir / "stdout.txt").string(),
                          dir / "stderr.txt"),
            0)
      << test::ReadBytes(dir / "stderr.txt");
  for (const char* f : {"walk_vs_reference.csv", "walk2_vs_reference.csv", "walk_angles.png", "walk2_angles.png",
                        "walk_marker_errors.png", "walk2_marker_errors.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / f)) << f;
  }
  const std::string stdout_text = test::ReadBytes(dir / "stdout.txt");
  // truth.mot is legtrack's (WriteMotionMot): its header says so, no knee-sign guess.
  EXPECT_NE(stdout_text.find("walk2.trc vs truth.mot (knee sign of legtrack)"), std::string::npos) << stdout_text;
}

// A new user's first run: --help describes every option and the outputs; a missing --out or a file
// of the wrong kind given as a trial says what to give instead (exit 2, nothing written).
TEST(ConvertBadInput, HelpDescribesEveryOptionAndFirstMistakesNameTheRemedy) {
  const auto dir = TempDir("convert_first_run");
  const std::string help = test::ToolStdout("legtrack-convert", "--help", dir);
  if (help.empty() && !std::filesystem::exists(dir / "legtrack-convert_stderr.txt")) {
    GTEST_SKIP() << "legtrack-convert not built";
  }
  EXPECT_EQ(test::OptionsWithoutDescription(help), std::vector<std::string>{}) << help;
  EXPECT_NE(help.find("Writes into --out, per trial: <trial>.mot"), std::string::npos) << help;
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, motion));
  WriteMotionMot(dir / "walk_ik.mot", motion);
  const auto error_of = [&](const std::string& args) {
    EXPECT_EQ(test::RunTool("legtrack-convert", "--quiet " + args, dir / "stderr.txt"), kExitInputError) << args;
    return test::ReadBytes(dir / "stderr.txt");
  };
  const std::string no_out = error_of((dir / "walk.trc").string());
  EXPECT_NE(no_out.find("--out: an output folder is required. Give --out DIR"), std::string::npos) << no_out;
  const std::string mot = error_of("--out " + (dir / "out").string() + " " + (dir / "walk_ik.mot").string());
  EXPECT_NE(mot.find("OpenSim motion (joint angles), not markers"), std::string::npos) << mot;
  const std::string folder = error_of("--out " + (dir / "out").string() + " " + dir.string());
  EXPECT_NE(folder.find(dir.string() + ": is a folder, not a marker recording"), std::string::npos) << folder;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// A model of another marker set (AddBiomechanics' subject model) given with a gait2354 recording: no
// frame could be posed, and the error says so instead of a run with every frame flagged.
TEST(ConvertReal, AModelOfAnotherMarkerSetIsNamedNotEveryFrameFlagged) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto tmp = TempDir("convert_other_set_model");
  const auto trial = mocap / "opensim_subject01_walk/subject01_walk1.trc";
  const int code = test::RunTool("legtrack-convert",
                                 "--quiet --no-prior --no-pictures --out " + (tmp / "out").string() + " --model " +
                                     (mocap / "addbio_opencap_subject4/Models/optimized_scale_and_markers.osim").string() +
                                     " " + trial.string(),
                                 tmp / "stderr.txt");
  if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
  EXPECT_EQ(code, kExitInputError);
  const std::string log = test::ReadBytes(tmp / "stderr.txt");
  EXPECT_NE(log.find(trial.string() + ": the model and the recording share fewer than 3 of the pelvis markers of set "
                                      "'gait2354' (shared: "),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("Give a model (--model) whose markers carry this recording's marker names"), std::string::npos) << log;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out"));
}

// A walking trial without --static whose set's knee and ankle landmarks are in the static trial only:
// the error names the landmarks the trial never shows.
TEST(ConvertReal, ATrialWithoutItsStaticLandmarksNamesThem) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  ConvertOptions options;
  options.out_dir = TempDir("convert_no_static") / "out";
  const auto trial = mocap / "opensim_subject01_walk/subject01_walk1.trc";
  const std::string error = ErrorOf([&] { ConvertOneTrial({trial, {}}, options); });
  EXPECT_NE(error.find(trial.string() + ": no frame shows every landmark of set 'gait2354' (never in this trial: "),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("R.Knee.Lat"), std::string::npos) << error;
  EXPECT_EQ(error.find("R.ASIS"), std::string::npos) << error;  // the pelvis markers are in the trial
  EXPECT_NE(error.find("Give a static trial with --static"), std::string::npos) << error;
}

// ---- Bad input of other labs' files: locked coordinates, units, no frame solved, outputs -----------

// `text` (an .osim) with <locked>true</locked> and the default value `value` (radians) in the
// coordinate `name`.
std::string WithLockedCoordinate(std::string text, const std::string& name, double value) {
  const size_t start = text.find("<Coordinate name=\"" + name + "\"");
  EXPECT_NE(start, std::string::npos) << name;
  const size_t end = text.find("</Coordinate>", start);
  std::string coordinate = text.substr(start, end - start);
  coordinate = std::regex_replace(coordinate, std::regex("<locked>false</locked>"), "<locked>true</locked>");
  coordinate = std::regex_replace(coordinate, std::regex("<default_value>[^<]*</default_value>"),
                                  "<default_value>" + FormatDouble(value) + "</default_value>");
  EXPECT_NE(coordinate.find("<locked>true</locked>"), std::string::npos) << name;
  return text.replace(start, end - start, coordinate);
}

// A walking trial of the generated model, simulated, in a TRC whose header states `stated` units while
// its numbers are in `actual` ones.
std::filesystem::path MislabelledTrc(const std::filesystem::path& dir, const std::string& name, LengthUnit actual,
                                     const std::string& stated) {
  const LegModel model = GenerateLegModel({});
  Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  TrcWriteOptions write;
  write.units = actual;
  const std::filesystem::path path = dir / name;
  WriteTrc(path, SimulateMarkers(model, motion), write);
  std::string text = test::ReadBytes(path);
  const std::string from = "\t" + LengthUnitToString(actual) + "\t";
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, from.size(), "\t" + stated + "\t");
  test::WriteBytes(path, text);
  return path;
}

// An .osim with locked coordinates (subtalar, as many gait models have it): IK holds each at its
// default value and solves every frame (it used to flag every frame with Ceres' infeasible-bounds text
// and exit 0). The other joints agree with the same model unlocked where its free subtalar is near the
// locked value; the summary says what is held. --lock on the locked model still runs (it did not).
TEST(ConvertReal, LockedOsimCoordinatesAreHeldAtTheirDefaultValue) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const auto dir = mocap / "opensim_subject01_walk";
  const auto tmp = TempDir("convert_locked_osim");
  const std::string text = test::ReadBytes(dir / "model/subject01_simbody.osim");
  constexpr double kLockedLeft = 0.1;  // rad: a default value other than 0, held as it is
  test::WriteBytes(tmp / "locked.osim", WithLockedCoordinate(WithLockedCoordinate(text, "subtalar_angle_r", 0.0),
                                                             "subtalar_angle_l", kLockedLeft));
  OsimReadSummary summary;
  const OsimLegModelAndChain locked = ReadOsimLegModelAndChain(tmp / "locked.osim", {}, &summary);
  const OsimLegModelAndChain free = ReadOsimLegModelAndChain(dir / "model/subject01_simbody.osim");
  const double held_left = locked.model.joint_limits()[kSubtalarAngleL].lower;
  EXPECT_NEAR(std::abs(held_left), kLockedLeft, 1e-12);
  EXPECT_NE(summary.BriefReport().find("subtalar_angle_r = "), std::string::npos);
  EXPECT_NE(summary.BriefReport().find("locked in the file: held at 0.00 deg"), std::string::npos) << summary.BriefReport();
  ConvertOptions options;
  options.out_dir = tmp / "unused";
  const ConvertTrial trial{dir / "subject01_walk1.trc", {}};
  const ConvertedTrial ours = ConvertOneTrial(trial, options, &locked.model, &locked.chain);
  const ConvertedTrial reference = ConvertOneTrial(trial, options, &free.model, &free.chain);
  ASSERT_EQ(ours.ik.frames.size(), 151u);
  EXPECT_EQ(ours.ik.summary.num_flagged, 0) << ours.ik.summary.BriefReport();
  double worst[2] = {0, 0};  // other joints of the leg, where the free subtalar is within 1 deg of the held value
  int compared[2] = {0, 0};
  for (size_t f = 0; f < ours.ik.frames.size(); ++f) {
    const JointAngles& a = ours.ik.frames[f].pose.angles;
    EXPECT_EQ(a[kSubtalarAngleR], 0.0) << f;
    EXPECT_EQ(a[kSubtalarAngleL], held_left) << f;
    if (reference.ik.frames[f].flagged) continue;
    const JointAngles& b = reference.ik.frames[f].pose.angles;
    for (int side = 0; side < 2; ++side) {
      const int subtalar = side == 0 ? kSubtalarAngleR : kSubtalarAngleL;
      if (std::abs(b[subtalar] - a[subtalar]) > 1.0 * kDeg) continue;
      ++compared[side];
      for (int j = 0; j < kNumJoints; ++j) {
        if (j == subtalar || (j < kHipFlexionL ? 0 : 1) != side) continue;
        worst[side] = std::max(worst[side], std::abs(a[j] - b[j]));
      }
    }
  }
  std::printf("locked subtalar vs free: %d / %d frames compared, worst other joint %.2f / %.2f deg (right / left)\n",
              compared[0], compared[1], worst[0] / kDeg, worst[1] / kDeg);
  EXPECT_GT(compared[0] + compared[1], 10);
  // The angle picture says what is held, and at what.
  char left_title[96];
  std::snprintf(left_title, sizeof(left_title), "subtalar inversion (right held at 0, left held at %.1f deg)",
                held_left / kDeg);
  EXPECT_EQ(TrialAnglesChart(ours).panels[5].title, left_title);
  EXPECT_LT(std::max(worst[0], worst[1]), 2.0 * kDeg);  // measured 0.72 / 1.38 deg over 21 / 26 frames
  // The command line, with and without --lock: exit 0, every frame in the .mot, subtalar held.
  for (const std::string lock : {"", " --lock subtalar_angle_r"}) {
    const auto out = tmp / (lock.empty() ? "out" : "out_lock");
    const int code = test::RunTool("legtrack-convert",
                                   "--quiet --no-prior --no-pictures --out " + out.string() + lock + " --model " +
                                       (tmp / "locked.osim").string() + " " + (dir / "subject01_walk1.trc").string(),
                                   tmp / "stderr.txt");
    if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
    ASSERT_EQ(code, 0) << lock << test::ReadBytes(tmp / "stderr.txt");
    const OpenSimStorage mot = ReadOpenSimStorage(out / "subject01_walk1.mot");
    ASSERT_EQ(mot.NumRows(), 151u) << lock;
    const int right = mot.ColumnIndex("subtalar_angle_r"), left = mot.ColumnIndex("subtalar_angle_l");
    ASSERT_GE(right, 0);
    ASSERT_GE(left, 0);
    for (const auto& row : mot.rows) {
      EXPECT_EQ(row[right], 0.0);
      EXPECT_NEAR(row[left], held_left / kDeg, 1e-6);
    }
  }
}

// A trial none of whose frames can be solved (here the right foot's two markers never seen together:
// RHEE only in the first frame, RTOE only in the second) fails with the reason and exit 2, nothing
// written (it used to exit 0 with every frame flagged); with a reference the error names that cause,
// not the reference's time range.
TEST(ConvertBadInput, NoFrameSolvedFailsWithTheCauseNotAReferenceRange) {
  const auto dir = TempDir("convert_nothing_solved");
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  MarkerRecording rec = SimulateMarkers(model, motion);
  for (int f = 0; f < rec.NumFrames(); ++f) {
    if (f != 0) rec.SetMissing(f, rec.MarkerIndex("RHEE"));
    if (f != 1) rec.SetMissing(f, rec.MarkerIndex("RTOE"));
  }
  WriteTrc(dir / "walk.trc", rec);
  WriteMotionMot(dir / "truth.mot", motion);
  WriteLegModel(dir / "model.yaml", model);
  const std::string frames = std::to_string(rec.NumFrames());
  for (const std::string& reference : {std::string(), " --reference " + (dir / "truth.mot").string()}) {
    const int code = test::RunTool("legtrack-convert",
                                   "--quiet --no-pictures --marker-set plug_in_gait --model " + (dir / "model.yaml").string() +
                                       " --out " + (dir / "out").string() + reference + " " + (dir / "walk.trc").string(),
                                   dir / "stderr.txt");
    if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
    EXPECT_EQ(code, kExitInputError) << reference;
    const std::string log = test::ReadBytes(dir / "stderr.txt");
    EXPECT_NE(log.find((dir / "walk.trc").string() + ": no frame could be solved (walk.trc: " + frames + " of " +
                       frames + " frames flagged"),
              std::string::npos)
        << log;
    EXPECT_NE(log.find("RHEE"), std::string::npos) << log;
    EXPECT_EQ(log.find("falls within"), std::string::npos) << log;
    EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;  // one line
    EXPECT_FALSE(std::filesystem::exists(dir / "out")) << reference;
  }
}

// A solver failure is told in our words, one line without Ceres' addresses: here a marker 1e300 m
// away makes the cost overflow in one frame.
TEST(InverseKinematics, SolverFailureIsOneLineInOurWords) {
  const LegModel model = GenerateLegModel({});
  MarkerRecording rec = test::ShortWalkingMarkers(model);
  rec.SetPosition(2, rec.MarkerIndex("RTOE"), Eigen::Vector3d(1e300, 0, 0));
  InverseKinematicsOptions options;
  options.filter.cutoff_hz = 0.0;
  options.gap_outliers.enabled = false;
  const IkTrialResult result = SolveTrial(model, BuiltinMarkerSet("plug_in_gait"), rec, options);
  ASSERT_TRUE(result.frames[2].flagged);
  const std::string reason = result.frames[2].FlagReason();
  EXPECT_EQ(reason.rfind("solver: ", 0), 0u) << reason;
  EXPECT_EQ(reason.find('\n'), std::string::npos) << reason;
  EXPECT_EQ(reason.find("0x"), std::string::npos) << reason;
  EXPECT_EQ(reason, "solver: the marker cost could not be evaluated (a non-finite value)");  // not Ceres' text
  EXPECT_FALSE(result.frames[1].flagged);
}

// A unit mislabelled by a factor of 10 or more (a TRC in metres that says mm: a 1.7 mm subject that
// used to convert, "looking static") is an error saying what was measured, the unit the numbers are
// probably in and where to change it; the other way round too.
TEST(ConvertBadInput, MislabelledUnitsAreNamedWithTheSizeMeasured) {
  const auto dir = TempDir("convert_units");
  ConvertOptions options;
  options.out_dir = dir / "out";
  struct Case {
    LengthUnit actual;
    const char* stated;
    const char* likely;
  };
  for (const Case& c : {Case{LengthUnit::kMetre, "mm", "m"}, Case{LengthUnit::kMillimetre, "m", "mm"},
                        Case{LengthUnit::kCentimetre, "mm", "cm"}}) {
    const auto trial = MislabelledTrc(dir, std::string("walk_") + c.stated + ".trc", c.actual, c.stated);
    testing::internal::CaptureStderr();
    const std::string error = ErrorOf([&] { RunConvert({{trial, {}}}, options); });
    const std::string log = testing::internal::GetCapturedStderr();
    EXPECT_EQ(error.rfind(trial.string() + ": the markers of set 'plug_in_gait' span ", 0), 0u) << error;
    EXPECT_NE(error.find(std::string("read in the file's Units ") + c.stated + " on line 3"), std::string::npos) << error;
    EXPECT_NE(error.find("the stated unit is probably wrong (in " + std::string(c.likely) + " they span "),
              std::string::npos)
        << error;
    EXPECT_NE(error.find(std::string("change Units on line 3 of the file from ") + c.stated + " to " + c.likely),
              std::string::npos)
        << error;
    EXPECT_EQ(log.find("looks like a static"), std::string::npos) << log;
    EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  }
  // The same in a static trial given beside a right one.
  const auto good = MislabelledTrc(dir, "walk.trc", LengthUnit::kMetre, "m");
  const auto bad_static = MislabelledTrc(dir, "static_mm.trc", LengthUnit::kMetre, "mm");
  const std::string error = ErrorOf([&] { RunConvert({{good, bad_static}}, options); });
  EXPECT_EQ(error.rfind(bad_static.string() + ": the markers of set 'plug_in_gait' span ", 0), 0u) << error;
}

// A reference whose knee sign is guessed is labelled by what decided it (not as gait2354: a Hamner
// file would be no gait2354 one), and the note in legtrack-convert names convert's own option.
TEST(ConvertBadInput, GuessedKneeSignIsLabelledByTheMedianAndNamesConvertsOption) {
  const auto dir = TempDir("convert_knee_sign");
  const LegModel model = GenerateLegModel({});
  const Motion motion = NoiseFreeMotion(MotionKind::kWalking, model);
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, motion));
  std::vector<std::string> labels = {"time"};
  for (const auto& name : kJointNames) labels.emplace_back(name);
  std::vector<std::vector<double>> rows;
  for (size_t f = 0; f < motion.NumFrames(); ++f) {
    std::vector<double> row = {motion.times[f]};
    for (int j = 0; j < kNumJoints; ++j) row.push_back((j == kKneeAngleR || j == kKneeAngleL ? -1.0 : 1.0) * motion.poses[f].angles[j]);
    rows.push_back(row);
  }
  WriteOpenSimMotion(dir / "hamner_ik.mot", "Coordinates", labels, rows, /*in_degrees=*/false);
  WriteLegModel(dir / "model.yaml", model);
  for (const std::string model_option : {"", " --reference-model hamner"}) {
    const int code = test::RunTool("legtrack-convert",
                                   "--no-pictures --no-prior --cutoff 0 --marker-set plug_in_gait --model " +
                                       (dir / "model.yaml").string() + " --out " + (dir / "out").string() +
                                       " --reference " + (dir / "hamner_ik.mot").string() + model_option + " " +
                                       (dir / "walk.trc").string() + " > " + (dir / "stdout.txt").string(),
                                   dir / "stderr.txt");
    if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
    ASSERT_EQ(code, 0) << test::ReadBytes(dir / "stderr.txt");
    const std::string log = test::ReadBytes(dir / "stderr.txt"), table = test::ReadBytes(dir / "stdout.txt");
    EXPECT_EQ(log.find("legtrack-prior"), std::string::npos) << log;
    EXPECT_EQ(table.find("gait2354"), std::string::npos) << table;
    if (model_option.empty()) {
      EXPECT_NE(log.find("hamner_ik.mot: knee flexion taken as negative (median knee angle -"), std::string::npos) << log;
      EXPECT_NE(log.find("--reference-model"), std::string::npos) << log;
      EXPECT_NE(table.find("walk.trc vs hamner_ik.mot (knee sign auto: negative in flexion, median knee angle -"),
                std::string::npos)
          << table;
    } else {
      EXPECT_NE(table.find("walk.trc vs hamner_ik.mot (knee sign of hamner)"), std::string::npos) << table;
    }
    // Without a prior the table counts no training samples.
    EXPECT_EQ(table.find("training samples:"), std::string::npos) << table;
    EXPECT_NE(table.find("no training set or prior written (--no-prior)"), std::string::npos) << table;
    std::filesystem::remove_all(dir / "out");
  }
}

// --out that is a regular file, or on a read-only file system: a located message and exit 2 before
// any work (it was "unexpected failure" with the file system's own text), the file left as it was.
TEST(ConvertBadInput, OutputThatIsAFileOrReadOnlyIsNamedBeforeAnyWork) {
  const auto dir = TempDir("convert_out_file");
  const LegModel model = GenerateLegModel({});
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model)));
  test::WriteBytes(dir / "out", "a user's file");
  const int code = test::RunTool("legtrack-convert", "--quiet --out " + (dir / "out").string() + " " + (dir / "walk.trc").string(),
                                 dir / "stderr.txt");
  if (code == -2) GTEST_SKIP() << "legtrack-convert not built";
  EXPECT_EQ(code, kExitInputError);
  const std::string log = test::ReadBytes(dir / "stderr.txt");
  EXPECT_NE(log.find("--out " + (dir / "out").string() + ": is a file, where a folder is to be written"), std::string::npos)
      << log;
  EXPECT_EQ(log.find("unexpected"), std::string::npos) << log;
  EXPECT_EQ(test::ReadBytes(dir / "out"), "a user's file");
  // Read-only: the library and the tool.
  std::filesystem::create_directories(dir / "ro");
  const int ro = test::RunWithSmallFilesystem(dir / "ro", 1 << 20, /*read_only=*/true, [&] {
    ConvertOptions options;
    options.out_dir = dir / "ro" / "out";
    const std::string error = ErrorOf([&] { RunConvert({{dir / "walk.trc", {}}}, options); });
    if (error.find("--out " + (dir / "ro" / "out").string() + ": cannot write into " + (dir / "ro").string()) ==
        std::string::npos) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 1;
    }
    return test::RunTool("legtrack-convert", "--quiet --out " + (dir / "ro" / "out").string() + " " +
                                                 (dir / "walk.trc").string(),
                         dir / "stderr_ro.txt");
  });
  if (ro == test::kNoMount) GTEST_SKIP() << "cannot mount a read-only file system here";
  EXPECT_EQ(ro, kExitInputError) << test::ReadBytes(dir / "stderr_ro.txt");
  EXPECT_NE(test::ReadBytes(dir / "stderr_ro.txt").find("read-only file system"), std::string::npos)
      << test::ReadBytes(dir / "stderr_ro.txt");
}

// convert's outputs go through one transaction: a folder where the last file (convert.yaml) goes, or
// a disk that fills midway, leaves no result file (it used to leave the angles, errors and prior
// beside a failed convert.yaml); a folder the run made is removed again.
TEST(ConvertBadInput, AFailureMidwayLeavesNoPartialResultSet) {
  const auto dir = TempDir("convert_transaction");
  const LegModel model = GenerateLegModel({});
  WriteTrc(dir / "walk.trc", SimulateMarkers(model, NoiseFreeMotion(MotionKind::kWalking, model)));
  ConvertOptions options;
  options.out_dir = dir / "out";
  std::filesystem::create_directories(dir / "out" / "convert.yaml");
  const std::string error = ErrorOf([&] { RunConvert({{dir / "walk.trc", {}}}, options); });
  EXPECT_NE(error.find((dir / "out" / "convert.yaml").string()), std::string::npos) << error;
  EXPECT_NE(error.find("is a folder"), std::string::npos) << error;
  std::vector<std::string> left;
  for (const auto& e : std::filesystem::directory_iterator(dir / "out")) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"convert.yaml"});
  // A full disk: 64 KiB hold the first files but not all.
  std::filesystem::create_directories(dir / "small");
  const int full = test::RunWithSmallFilesystem(dir / "small", 64 << 10, /*read_only=*/false, [&] {
    ConvertOptions o;
    o.out_dir = dir / "small" / "out";
    const std::string e = ErrorOf([&] { RunConvert({{dir / "walk.trc", {}}}, o); });
    std::error_code ec;
    const bool anything = std::filesystem::exists(dir / "small" / "out", ec);
    std::fprintf(stderr, "%s\n", e.c_str());
    return e == "(no error)" ? 3 : anything ? 4 : 0;
  });
  if (full == test::kNoMount) GTEST_SKIP() << "cannot mount a small file system here";
  EXPECT_EQ(full, 0);
}

}  // namespace
}  // namespace legtrack
