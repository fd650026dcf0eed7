#include "prior/training_set.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <numbers>

#include "core/cli.h"
#include "core/csv.h"
#include "core/data_dir.h"
#include "core/option_cli.h"
#include "core/option_yaml.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/joints.h"
#include "core/opensim_storage.h"
#include "model/motion.h"
#include "model/motion_io.h"
#include "prior/kernel_width.h"
#include "prior/prior_file.h"
#include "prior/prior_tool.h"
#include "prior/synthetic.h"
#include "tests/cli_help.h"
#include "tests/option_flags.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;
using ::legtrack::test::ErrorOf;
using ::legtrack::test::ReadBytes;
using ::legtrack::test::RunTool;

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

TrainingSetOptions WithRate(double rate) {
  TrainingSetOptions options;
  options.sample_rate = rate;
  return options;
}
TrainingSetOptions WithCsvRate(double rate) {
  TrainingSetOptions options;
  options.csv_rate = rate;
  return options;
}
TrainingSetOptions WithModel(const std::string& model) {
  TrainingSetOptions options;
  options.source_model = model;
  return options;
}

std::vector<std::string> AllJoints() { return {kJointNames.begin(), kJointNames.end()}; }

// A walking-like recording sampled at `rate` over `duration` seconds, with a time column.
void WriteWalkingCsv(const fs::path& path, double rate, double duration) {
  std::vector<std::string> header = {"time"};
  for (const auto n : kJointNames) header.emplace_back(n);
  std::vector<std::vector<double>> rows;
  for (int f = 0; f / rate <= duration; ++f) {
    const double t = f / rate;
    const auto a = WalkingLikeAngles(t / 1.1);
    std::vector<double> row = {t};
    row.insert(row.end(), a.begin(), a.end());
    rows.push_back(row);
  }
  WriteNumericCsv(path, header, rows);
}

BuildPriorOptions BuildOptions(const fs::path& dir, std::vector<fs::path> inputs) {
  BuildPriorOptions options;
  options.inputs = std::move(inputs);
  options.out = dir / "prior.yaml";
  return options;
}

void ExpectNothingWritten(const fs::path& dir) {
  EXPECT_FALSE(fs::exists(dir / "prior.yaml"));
  EXPECT_FALSE(fs::exists(dir / "prior.samples.csv"));
}

TEST(TrainingSet, ResamplingA100HzRecordingTo60HzGivesTheSameSigmaAsRecordingAt60Hz) {
  const fs::path dir = TempDir("resample");
  // One gait cycle (1.1 s): repeated identical cycles would make other cycles' frames the nearest
  // neighbours, and sigma would no longer depend on the frame interval.
  WriteWalkingCsv(dir / "at100.csv", 100.0, 1.05);
  WriteWalkingCsv(dir / "at60.csv", 60.0, 1.05);
  const TrainingSet resampled = BuildTrainingSet({dir / "at100.csv"}, {});
  const TrainingSet direct = BuildTrainingSet({dir / "at60.csv"}, {});
  EXPECT_EQ(resampled.num_samples(), direct.num_samples());
  const double sigma_resampled = ComputeNearestNeighborStatistics(resampled.samples).max;
  const double sigma_direct = ComputeNearestNeighborStatistics(direct.samples).max;
  EXPECT_NEAR(sigma_resampled / sigma_direct, 1.0, 0.05);
  // Not resampled, the 100 Hz recording would give a sigma about 0.6 times as large.
  const TrainingSet raw = BuildTrainingSet({dir / "at100.csv"}, WithRate(100.0));
  EXPECT_LT(ComputeNearestNeighborStatistics(raw.samples).max / sigma_direct, 0.7);
}

TEST(TrainingSet, EachInputIsReadOnceAndItsHashIsOfTheBytesParsed) {
  const fs::path dir = TempDir("read_once");
  WriteWalkingCsv(dir / "walk.csv", 60.0, 1.0);
  MotionOptions options;
  options.num_cycles = 1;
  WriteMotionMot(dir / "walk.mot", GenerateMotion(options));
  const std::vector<fs::path> inputs = {dir / "walk.csv", dir / "walk.mot"};
  test::FileOpenCounter opens(inputs);
  ASSERT_TRUE(opens.ok()) << "inotify is needed to count the opens";
  const TrainingSet set = BuildTrainingSet(inputs, {});
  ASSERT_EQ(set.num_trials(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(opens.Opens(inputs[i]), 1) << inputs[i];
    // Sha256OfBytes of the file's bytes read here (its own vector is checked in io_test).
    EXPECT_EQ(set.recordings[i].sha256, Sha256OfBytes(ReadBytes(inputs[i]))) << inputs[i];
  }
}

TEST(TrainingSet, ResampleLinearInterpolatesOntoTheTargetTimes) {
  std::vector<double> t = {0.0, 0.01, 0.02, 0.03, 0.04, 0.05};
  std::vector<std::array<double, 12>> v(t.size());
  for (size_t i = 0; i < t.size(); ++i) v[i].fill(3.0 * t[i]);
  const auto out = ResampleLinear(t, v, 60.0);
  ASSERT_EQ(out.size(), 4u);  // 0, 1/60, 2/60, 3/60 (<= 0.05)
  for (size_t k = 0; k < out.size(); ++k) EXPECT_NEAR(out[k][5], 3.0 * k / 60.0, 1e-15);
}

TEST(TrainingSet, CsvWithoutTimeIsTakenAtTheTargetRateUnlessTheCsvRateSaysOtherwise) {
  const fs::path dir = TempDir("csv_rate");
  std::vector<std::vector<double>> rows;
  for (int f = 0; f < 101; ++f) {
    const auto a = WalkingLikeAngles(f / 110.0);
    rows.emplace_back(a.begin(), a.end());
  }
  WriteNumericCsv(dir / "a.csv", AllJoints(), rows);
  EXPECT_EQ(BuildTrainingSet({dir / "a.csv"}, {}).num_samples(), 101);
  EXPECT_EQ(BuildTrainingSet({dir / "a.csv"}, WithCsvRate(100.0)).num_samples(), 61);
}

// legtrack's own training-set CSV has no time column but states its rate in its comment line: one
// written at 100 Hz (legtrack-convert --rate 100) is resampled to the build's 60 Hz, not read as 60 Hz.
TEST(TrainingSet, LegtrackCsvWithoutTimeIsReadAtTheRateItsHeaderStates) {
  const fs::path dir = TempDir("stated_rate");
  WriteWalkingCsv(dir / "walk.csv", 100.0, 2.0);
  const TrainingSet at100 = BuildTrainingSet({dir / "walk.csv"}, WithRate(100.0));
  ASSERT_EQ(at100.num_samples(), 201);
  WriteTrainingSetCsv(dir / "training.csv", at100);
  const TrainingSet resampled = BuildTrainingSet({dir / "training.csv"}, {});
  EXPECT_EQ(resampled.recordings[0].source_rate, 100.0);
  EXPECT_EQ(resampled.num_samples(), 121);  // 2 s at 60 Hz
  EXPECT_EQ(resampled.num_samples(), BuildTrainingSet({dir / "walk.csv"}, {}).num_samples());
  // An explicit csv_rate wins, with a warning naming both rates.
  testing::internal::CaptureStderr();
  const TrainingSet as_asked = BuildTrainingSet({dir / "training.csv"}, WithCsvRate(60.0));
  const std::string warning = testing::internal::GetCapturedStderr();
  EXPECT_EQ(as_asked.num_samples(), 201);
  EXPECT_THAT(warning, HasSubstr("training.csv: its header says 100 Hz, read at csv_rate 60 Hz as asked"));
  // A CSV without legtrack's line is taken at sample_rate as before.
  const CsvTable written = ReadNumericCsv(dir / "training.csv");
  WriteNumericCsv(dir / "plain.csv", written.header, written.rows);
  EXPECT_EQ(BuildTrainingSet({dir / "plain.csv"}, {}).num_samples(), 201);
}

TEST(TrainingSet, CsvWithAMissingColumnIsAnErrorAndNothingIsWritten) {
  const fs::path dir = TempDir("missing_column");
  WriteBytes(dir / "a.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\n0.2,0.3\n");
  BuildPriorOptions options = BuildOptions(dir, {dir / "a.csv"});
  options.training.joints = {"hip_flexion_r", "knee_angle_r", "ankle_angle_r"};
  const std::string message = ErrorOf([&] { BuildPrior(options); });
  EXPECT_THAT(message, HasSubstr("a.csv"));
  EXPECT_THAT(message, HasSubstr("'ankle_angle_r'"));
  EXPECT_THAT(message, HasSubstr("hip_flexion_r, knee_angle_r"));
  ExpectNothingWritten(dir);
}

TEST(TrainingSet, ANonNumberNamesItsLineAndColumnAndNothingIsWritten) {
  const fs::path dir = TempDir("non_number");
  WriteBytes(dir / "a.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\n0.2,zero\n");
  const std::string message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "a.csv"})); });
  EXPECT_THAT(message, HasSubstr("a.csv line 3, column 2 ('knee_angle_r')"));
  EXPECT_THAT(message, HasSubstr("'zero' is not a number"));
  ExpectNothingWritten(dir);
}

TEST(TrainingSet, NanIsAnErrorAndNothingIsWritten) {
  const fs::path dir = TempDir("nan");
  WriteBytes(dir / "a.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\nnan,0.3\n0.3,0.3\n");
  const std::string message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "a.csv"})); });
  EXPECT_THAT(message, HasSubstr("a.csv line 3, column 1 ('hip_flexion_r')"));
  ExpectNothingWritten(dir);
}

TEST(TrainingSet, FewerThanTwoDistinctSamplesIsAnErrorAndNothingIsWritten) {
  const fs::path dir = TempDir("one_distinct");
  WriteBytes(dir / "a.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\n0.1,0.2\n0.1,0.2\n");
  BuildPriorOptions options = BuildOptions(dir, {dir / "a.csv"});
  options.training.joints = {"hip_flexion_r", "knee_angle_r"};
  const std::string message = ErrorOf([&] { BuildPrior(options); });
  EXPECT_THAT(message, HasSubstr("1 distinct sample (3 rows)"));
  EXPECT_THAT(message, HasSubstr("at least 2"));
  ExpectNothingWritten(dir);
}

TEST(TrainingSet, MotWithoutTheNeededCoordinatesIsAnErrorAndNothingIsWritten) {
  const fs::path dir = TempDir("mot_missing");
  WriteOpenSimMotion(dir / "a.mot", "Coordinates", {"time", "pelvis_tx", "hip_flexion_r", "knee_angle_r"},
                     {{0.0, 0.1, 10.0, -20.0}, {0.1, 0.2, 12.0, -25.0}, {0.2, 0.3, 14.0, -30.0}}, true);
  BuildPriorOptions options = BuildOptions(dir, {dir / "a.mot"});
  options.training.joints = {"hip_flexion_r", "knee_angle_r", "subtalar_angle_r"};
  const std::string message = ErrorOf([&] { BuildPrior(options); });
  EXPECT_THAT(message, HasSubstr("a.mot"));
  EXPECT_THAT(message, HasSubstr("no coordinate 'subtalar_angle_r'"));
  ExpectNothingWritten(dir);
  // A .mot with no joint coordinate at all.
  WriteOpenSimMotion(dir / "b.mot", "Coordinates", {"time", "pelvis_tx"}, {{0.0, 0.1}, {0.1, 0.2}}, true);
  EXPECT_THAT(ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "b.mot"})); }), HasSubstr("no joint coordinate"));
  ExpectNothingWritten(dir);
}

TEST(TrainingSet, MotInDegreesWithNegativeKneeMapsToRadiansAndPositiveFlexion) {
  const fs::path dir = TempDir("mot_degrees");
  std::vector<std::vector<double>> rows;
  for (int f = 0; f < 61; ++f) rows.push_back({f / 60.0, 10.0 + f, -30.0 - f * 0.5});
  WriteOpenSimMotion(dir / "a.mot", "Coordinates", {"time", "hip_flexion_r", "knee_angle_r"}, rows, true);
  const TrainingSet set = BuildTrainingSet({dir / "a.mot"}, WithModel("gait2354"));
  ASSERT_EQ(set.joint_names, (std::vector<std::string>{"hip_flexion_r", "knee_angle_r"}));
  EXPECT_NEAR(set.samples(0, 0), 10.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_NEAR(set.samples(1, 0), 30.0 * std::numbers::pi / 180.0, 1e-15);
  // auto detects the negative knee the same way; a positive-knee model keeps the sign.
  EXPECT_EQ(BuildTrainingSet({dir / "a.mot"}, {}).samples, set.samples);
  EXPECT_LT(BuildTrainingSet({dir / "a.mot"}, WithModel("rajagopal")).samples(1, 0), 0.0);
  EXPECT_THROW(BuildTrainingSet({dir / "a.mot"}, WithModel("gait9999")), InputError);
}

// The largest difference between a recording's knee_angle_r and the motion's, radians.
double KneeDifference(const AngleRecording& recording, const Motion& motion, double sign) {
  double largest = 0.0;
  for (size_t i = 0; i < motion.NumFrames(); ++i) {
    largest = std::max(largest, std::abs(recording.angles[i][kKneeAngleR] - sign * motion.poses[i].angles[kKneeAngleR]));
  }
  return largest;
}

// The same table as `mot` without its header text: what another program's .mot of the motion holds.
void WriteWithoutHeaderText(const fs::path& mot, const fs::path& out) {
  const OpenSimStorage storage = ReadOpenSimStorage(mot);
  WriteOpenSimMotion(out, storage.name, storage.column_labels, storage.rows, storage.in_degrees);
}

// A .mot legtrack wrote (WriteMotionMot, as legtrack-convert and legtrack-model pose do) says so in
// its header: it is read in our signs and labelled "legtrack", no guess, even where the guess would
// be wrong. The same table from another program is guessed as before.
TEST(TrainingSet, LegtrackMotIsReadInOurSignsWithoutAGuess) {
  const fs::path dir = TempDir("legtrack_mot");
  MotionOptions options;
  options.num_cycles = 1;
  Motion walk = GenerateMotion(options);
  WriteMotionMot(dir / "walk.mot", walk);
  const AngleRecording ours = ReadAngleRecording(dir / "walk.mot", {});
  EXPECT_EQ(ours.info.format, "opensim");
  EXPECT_EQ(ours.info.source_model, "legtrack");
  EXPECT_LT(KneeDifference(ours, walk, 1.0), 1e-12);
  WriteWithoutHeaderText(dir / "walk.mot", dir / "walk_other.mot");
  const AngleRecording other = ReadAngleRecording(dir / "walk_other.mot", {});
  EXPECT_EQ(other.info.source_model, "auto:rajagopal");  // walking: the median knee angle is flexed
  EXPECT_LT(KneeDifference(other, walk, 1.0), 1e-12);

  // Knees hyperextended throughout (median below -5 degrees): the guess would take them as gait2354's
  // flexion and negate them; the header keeps them as written.
  Motion hyper = walk;
  for (LegPose& pose : hyper.poses) {
    for (const int knee : {kKneeAngleR, kKneeAngleL}) pose.angles[knee] = -0.2 - 0.1 * pose.angles[knee];
  }
  WriteMotionMot(dir / "hyper.mot", hyper);
  const AngleRecording hyper_ours = ReadAngleRecording(dir / "hyper.mot", {});
  EXPECT_EQ(hyper_ours.info.source_model, "legtrack");
  EXPECT_LT(KneeDifference(hyper_ours, hyper, 1.0), 1e-12);
  WriteWithoutHeaderText(dir / "hyper.mot", dir / "hyper_other.mot");
  const AngleRecording hyper_other = ReadAngleRecording(dir / "hyper_other.mot", {});
  EXPECT_EQ(hyper_other.info.source_model, "auto:gait2354");
  EXPECT_LT(KneeDifference(hyper_other, hyper, -1.0), 1e-12);
  // A model named on the command line still wins over the header.
  const AngleRecording named = ReadAngleRecording(dir / "hyper.mot", WithModel("gait2354"));
  EXPECT_EQ(named.info.source_model, "gait2354");
  EXPECT_LT(KneeDifference(named, hyper, -1.0), 1e-12);
}

// The header the writer has put in every .mot so far, as bytes: files written before the marker
// was named keep being recognised. The knee is hyperextended, so a guess would negate it.
TEST(TrainingSet, MotHeaderOfEarlierLegtrackVersionsIsRecognised) {
  const fs::path dir = TempDir("legtrack_mot_bytes");
  WriteBytes(dir / "old.mot",
             "walk\nversion=1\nnRows=3\nnColumns=3\ninDegrees=yes\n\n"
             "Written by legtrack. Angles in degrees, translations in metres. Joint angles use legtrack's\n"
             "anatomical signs (knee flexion positive). Pelvis in OpenSim's Y-up ground, rotations\n"
             "Z (pelvis_tilt), X (pelvis_list), Y (pelvis_rotation), body-fixed.\n"
             "endheader\ntime\thip_flexion_r\tknee_angle_r\n0\t10\t-20\n0.01\t12\t-25\n0.02\t14\t-30\n");
  const OpenSimStorage storage = ReadOpenSimStorage(dir / "old.mot");
  EXPECT_TRUE(storage.WrittenByLegtrack());
  ASSERT_EQ(storage.header_text.size(), 3u);
  EXPECT_EQ(storage.header_text[2], "Z (pelvis_tilt), X (pelvis_list), Y (pelvis_rotation), body-fixed.");
  EXPECT_EQ(storage.HeaderValue("nRows"), "3");
  const AngleRecording recording = ReadAngleRecording(dir / "old.mot", {});
  EXPECT_EQ(recording.info.source_model, "legtrack");
  EXPECT_NEAR(recording.angles[0][kKneeAngleR], -20.0 * std::numbers::pi / 180.0, 1e-15);
  // Free text that only mentions legtrack is not the marker.
  WriteBytes(dir / "mention.mot",
             "Coordinates\nversion=1\ninDegrees=yes\nConverted from legtrack. Written by legtrack.\n"
             "endheader\ntime\tknee_angle_r\n0\t-20\n0.01\t-25\n");
  EXPECT_FALSE(ReadOpenSimStorage(dir / "mention.mot").WrittenByLegtrack());
  EXPECT_EQ(ReadAngleRecording(dir / "mention.mot", {}).info.source_model, "auto:gait2354");
}

// A training-set CSV legtrack wrote (WriteTrainingSetCsv: legtrack-convert's training.csv, a prior's
// samples) is labelled "legtrack" from its comment line, any other CSV "unknown"; the labels go into
// prior.yaml and `info` says what each recording was.
TEST(PriorTool, RecordingSourcesCarryThroughThePriorFileAndInfo) {
  const fs::path dir = TempDir("sources");
  WriteWalkingCsv(dir / "walk.csv", 100.0, 2.0);
  const TrainingSet walk = BuildTrainingSet({dir / "walk.csv"}, {});
  WriteTrainingSetCsv(dir / "training.csv", walk);
  const CsvTable written = ReadNumericCsv(dir / "training.csv");
  ASSERT_EQ(written.comments.size(), 1u);
  EXPECT_EQ(written.comments[0],
            "legtrack training set: joint angles in radians, legtrack's names and signs (knee flexion positive), 60 Hz; "
            "trial = index of the recording in the prior file");
  MotionOptions motion_options;
  motion_options.num_cycles = 2;
  const Motion motion = GenerateMotion(motion_options);
  WriteMotionMot(dir / "ours.mot", motion);
  WriteWithoutHeaderText(dir / "ours.mot", dir / "other.mot");
  BuildPrior(BuildOptions(dir, {dir / "walk.csv", dir / "training.csv", dir / "ours.mot", dir / "other.mot"}));

  const LoadedPrior prior = LoadPrior(dir / "prior.yaml");
  ASSERT_EQ(prior.file.recordings.size(), 4u);
  std::vector<std::string> sources;
  for (const RecordingInfo& r : prior.file.recordings) sources.push_back(r.format + " " + r.source_model);
  EXPECT_EQ(sources, (std::vector<std::string>{"csv unknown", "csv legtrack", "opensim legtrack", "opensim auto:rajagopal"}));
  const std::string info = PriorInfoReport(dir / "prior.yaml");
  EXPECT_THAT(info, HasSubstr((dir / "walk.csv").string() +
                              ": training-set CSV of unknown origin (read as legtrack's names and signs); 100 Hz, " +
                              std::to_string(walk.num_samples()) + " samples, sha256 "));
  EXPECT_THAT(info, HasSubstr((dir / "training.csv").string() + ": training-set CSV written by legtrack; 60 Hz, "));
  EXPECT_THAT(info, HasSubstr((dir / "ours.mot").string() + ": OpenSim motion written by legtrack; 60 Hz, "));
  EXPECT_THAT(info, HasSubstr((dir / "other.mot").string() +
                              ": OpenSim motion, knee sign of rajagopal (guessed from the knee angles); 60 Hz, "));
  EXPECT_THAT(info, Not(HasSubstr("(csv, csv")));

  // A prior file from before the CSV's origin was recorded says "csv"; info reads it as unknown.
  std::string text = ReadBytes(dir / "prior.yaml");
  const std::string unknown = "source_model: unknown";
  ASSERT_NE(text.find(unknown), std::string::npos) << text;
  text.replace(text.find(unknown), unknown.size(), "source_model: csv");
  WriteBytes(dir / "old.yaml", text);
  EXPECT_THAT(PriorInfoReport(dir / "old.yaml"),
              HasSubstr((dir / "walk.csv").string() + ": training-set CSV of unknown origin"));
}

TEST(TrainingSet, RealReferencesFromTwoModelFamiliesAgreeOnKneeFlexionSign) {
  const auto data = SharedDataDir();
  if (!data) GTEST_SKIP() << "shared data not found: " << SharedDataDirSearched();
  const fs::path mocap = *data / "mocap";
  const TrainingSet set = BuildTrainingSet(
      {mocap / "opensim_subject01_walk/reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot",
       mocap / "addbio_opencap_subject4/IK/walking1_ik.mot", mocap / "rajagopal_walk_subject11/reference_ik_rra/coordinates.sto"},
      {});
  // gait2354 has subtalar locked and Rajagopal none: 10 joints remain.
  EXPECT_EQ(set.dimension(), 10);
  ASSERT_EQ(set.num_trials(), 3);
  EXPECT_EQ(set.recordings[0].source_model, "auto:gait2354");
  EXPECT_EQ(set.recordings[1].source_model, "auto:rajagopal");
  const int knee = 3;  // hip_flexion_r hip_adduction_r hip_rotation_r knee_angle_r ...
  ASSERT_EQ(set.joint_names[knee], "knee_angle_r");
  for (int t = 0; t < 3; ++t) {
    double peak = -10.0;
    for (int i = 0; i < set.num_samples(); ++i) {
      if (set.trial[i] == t) peak = std::max(peak, set.samples(knee, i));
    }
    // Swing-phase knee flexion of walking: 55-75 degrees in every reference.
    EXPECT_GT(peak, 55.0 * std::numbers::pi / 180.0) << set.recordings[t].path;
    EXPECT_LT(peak, 80.0 * std::numbers::pi / 180.0) << set.recordings[t].path;
  }
  // The 1 kHz RRA coordinates are resampled to 60 Hz: 0.450-1.799 s -> 81 samples.
  EXPECT_EQ(set.recordings[2].num_samples, 81);
}

TEST(PriorFile, RereadsEqualWhatItWrote) {
  const fs::path dir = TempDir("roundtrip");
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 300, .samples_per_trial = 100});
  WritePrior(dir / "p.yaml", set, 0.0123456789012345, SigmaRule::kScott, {});
  const LoadedPrior loaded = LoadPrior(dir / "p.yaml");
  EXPECT_EQ(loaded.file.samples, fs::path("p.samples.csv"));
  EXPECT_EQ(loaded.file.sigma, 0.0123456789012345);
  EXPECT_EQ(loaded.file.sigma_rule, SigmaRule::kScott);
  EXPECT_EQ(loaded.file.num_samples, 300);
  EXPECT_EQ(loaded.training_set.samples, set.samples);
  EXPECT_EQ(loaded.training_set.trial, set.trial);
  EXPECT_EQ(loaded.training_set.joint_names, set.joint_names);
  ASSERT_EQ(loaded.file.recordings.size(), 3u);
  EXPECT_EQ(loaded.file.recordings[1].path, "synthetic#1");
}

TEST(PriorFile, UnknownKeysAndMismatchedSamplesAreErrorsWithPositions) {
  const fs::path dir = TempDir("bad_prior");
  const TrainingSet set = GenerateWalkingLikeTrainingSet({.num_samples = 50});
  WritePrior(dir / "p.yaml", set, 0.05, SigmaRule::kMaxNearestNeighbor, {});
  std::string text;
  {
    std::ifstream in(dir / "p.yaml");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  WriteBytes(dir / "typo.yaml", text + "sigmaa: 3\n");
  EXPECT_THAT(ErrorOf([&] { LoadPrior(dir / "typo.yaml"); }), HasSubstr("sigmaa"));
  std::string wrong_count = text;
  wrong_count.replace(wrong_count.find("num_samples: 50"), 15, "num_samples: 51");
  WriteBytes(dir / "count.yaml", wrong_count);
  const std::string message = ErrorOf([&] { LoadPrior(dir / "count.yaml"); });
  EXPECT_THAT(message, HasSubstr("count.yaml:"));
  EXPECT_THAT(message, HasSubstr("51"));
}

// A resampling rate of 1e9 Hz ended in bad_alloc; the rate is bounded, and so is the training set's
// size, both refused with what they would cost before anything is allocated.
TEST(TrainingSet, AHugeResamplingIsRefusedWithItsCost) {
  const fs::path dir = TempDir("huge_rate");
  WriteWalkingCsv(dir / "walk.csv", 60.0, 520.0);
  BuildPriorOptions options = BuildOptions(dir, {dir / "walk.csv"});
  options.training.sample_rate = 1e9;
  EXPECT_THAT(ErrorOf([&] { BuildPrior(options); }), HasSubstr("sample_rate: must be a rate in (0, 10000] Hz, got 1e+09"));
  options.training.sample_rate = 10000.0;
  EXPECT_THAT(ErrorOf([&] { BuildPrior(options); }),
              HasSubstr("walk.csv: resampled to 10000 Hz the training set would hold 5200001 samples (499 MB); at most "
                        "5000000 are used"));
  ExpectNothingWritten(dir);
}

// Angles in degrees where radians are expected gave a prior of sigma 313 degrees; now the file, the
// line, the value and the likely cause are named, and nothing is written. 1e300 the same.
TEST(TrainingSet, AnglesInDegreesAndAbsurdValuesAreNamedAndNothingIsWritten) {
  const fs::path dir = TempDir("degrees");
  WriteBytes(dir / "a.csv", "hip_flexion_r,knee_angle_r\n10.5,20\n40.2,75.3\n30,60\n");
  std::string message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "a.csv"})); });
  EXPECT_THAT(message, HasSubstr("a.csv line 2, column 'hip_flexion_r': hip_flexion_r reaches 10.5: that is 602 degrees "
                                 "read as radians, and no leg joint turns beyond 180 degrees"));
  EXPECT_THAT(message, HasSubstr("The file is probably in degrees: convert it to radians"));
  ExpectNothingWritten(dir);
  WriteBytes(dir / "b.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\n0.2,1e300\n0.3,0.3\n");
  message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "b.csv"})); });
  EXPECT_THAT(message, HasSubstr("b.csv line 3, column 'knee_angle_r': knee_angle_r reaches 1e+300"));
  EXPECT_THAT(message, HasSubstr("not a joint angle in radians"));
  ExpectNothingWritten(dir);
  // A .mot in degrees whose header says radians (inDegrees=no).
  WriteOpenSimMotion(dir / "c.mot", "Coordinates", {"time", "hip_flexion_r", "knee_angle_r"},
                     {{0.0, 10.0, 20.0}, {0.1, 12.0, 25.0}, {0.2, 14.0, 30.0}}, false);
  message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "c.mot"})); });
  EXPECT_THAT(message, HasSubstr("c.mot line "));
  EXPECT_THAT(message, HasSubstr("hip_flexion_r reaches 10: that is 573 degrees read as radians"));
  EXPECT_THAT(message, HasSubstr("inDegrees=no: write inDegrees=yes there if the values are degrees"));
  ExpectNothingWritten(dir);
  // A fixed sigma in degrees.
  WriteWalkingCsv(dir / "walk.csv", 60.0, 1.0);
  BuildPriorOptions options = BuildOptions(dir, {dir / "walk.csv"});
  options.sigma_rule = SigmaRule::kFixed;
  options.fixed_sigma = 5.0;
  EXPECT_THAT(ErrorOf([&] { BuildPrior(options); }), HasSubstr("--sigma: 5 is 286 degrees read as radians"));
  ExpectNothingWritten(dir);
}

// The prior's YAML path an existing folder: the samples CSV used to be written, then the YAML failed.
TEST(PriorTool, AFolderAtTheOutputIsNamedAndNothingIsWritten) {
  const fs::path dir = TempDir("out_folder");
  WriteWalkingCsv(dir / "walk.csv", 60.0, 1.0);
  fs::create_directories(dir / "prior.yaml");
  const std::string message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {dir / "walk.csv"})); });
  EXPECT_THAT(message, HasSubstr((dir / "prior.yaml").string() + ": is a folder"));
  EXPECT_THAT(message, Not(HasSubstr("Success")));
  EXPECT_FALSE(fs::exists(dir / "prior.samples.csv"));
  EXPECT_TRUE(fs::is_empty(dir / "prior.yaml"));
}

// The same on a full disk: neither file is left (the YAML without its samples, or the samples alone).
TEST(PriorTool, AFullDiskLeavesNeitherThePriorNorItsSamples) {
  const fs::path inputs = TempDir("full_inputs");
  WriteWalkingCsv(inputs / "walk.csv", 60.0, 30.0);
  const fs::path dir = TempDir("full");
  const int code = test::RunWithSmallFilesystem(dir, 64 * 1024, /*read_only=*/false, [&] {
    const std::string message = ErrorOf([&] { BuildPrior(BuildOptions(dir, {inputs / "walk.csv"})); });
    if (message.find("writing failed") == std::string::npos) return 1;
    return fs::is_empty(dir) ? 0 : 2;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  EXPECT_EQ(code, 0) << "1: the message, 2: a file was left";
}

TEST(PriorTool, EvalOfAnglesInDegreesAndAHugeSampleCountAreRefused) {
  const fs::path dir = TempDir("eval_degrees");
  WriteWalkingCsv(dir / "walk.csv", 60.0, 2.0);
  BuildPriorOptions options = BuildOptions(dir, {dir / "walk.csv"});
  options.training.joints = {"hip_flexion_r", "knee_angle_r"};
  BuildPrior(options);
  WriteBytes(dir / "q.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\n25,60\n");
  EXPECT_THAT(ErrorOf([&] { EvaluatePriorCsv(dir / "prior.yaml", dir / "q.csv", dir / "r.csv"); }),
              HasSubstr("q.csv line 3, column 'hip_flexion_r': hip_flexion_r reaches 25: that is 1,432 degrees"));
  EXPECT_FALSE(fs::exists(dir / "r.csv"));
  // 2e9 poses ended in bad_alloc; refused at once with what they would cost.
  const std::string message = ErrorOf([&] { SamplePriorCsv(dir / "prior.yaml", {2000000000, 1}, dir / "s.csv"); });
  EXPECT_THAT(message, HasSubstr("--count 2000000000: 2000000000 poses of 2 joints would take about "));
  EXPECT_THAT(message, HasSubstr("GB of memory and 88.0 GB of CSV; at most 1000000 poses are drawn in one run"));
  EXPECT_FALSE(fs::exists(dir / "s.csv"));
}

// Another legtrack file given as the prior says what it is.
TEST(PriorFile, ATargetOrModelGivenAsThePriorIsNamedForWhatItIs) {
  const fs::path dir = TempDir("wrong_kind");
  WriteBytes(dir / "cube.yaml", "family: tag36h11\ntags: []\n");
  EXPECT_THAT(ErrorOf([&] { LoadPrior(dir / "cube.yaml"); }),
              HasSubstr("cube.yaml: this is a calibration target file (it has 'family:' and 'tags:'), not a pose prior file"));
  WriteBytes(dir / "model.yaml", "format: legtrack_leg_model\nversion: 1\n");
  EXPECT_THAT(ErrorOf([&] { LoadPrior(dir / "model.yaml"); }), HasSubstr("this is a leg model file"));
}

TEST(PriorTool, BuildInfoEvalAndSampleWorkTogether) {
  const fs::path dir = TempDir("tool");
  WriteWalkingCsv(dir / "walk.csv", 100.0, 3.0);
  WriteWalkingCsv(dir / "walk2.csv", 60.0, 2.0);
  BuildPriorOptions options = BuildOptions(dir, {dir / "walk.csv", dir / "walk2.csv"});
  const BuildPriorSummary summary = BuildPrior(options);
  EXPECT_EQ(summary.dimension, 12);
  EXPECT_EQ(summary.num_trials, 2);
  EXPECT_EQ(summary.sigma, summary.kernel_width.max_nearest_neighbor);
  const std::string info = PriorInfoReport(dir / "prior.yaml");
  EXPECT_THAT(info, HasSubstr("silverman"));
  EXPECT_THAT(info, HasSubstr("leave_one_trial_out"));
  EXPECT_THAT(info, HasSubstr("knee_angle_r"));
  EXPECT_THAT(info, HasSubstr("; 100 Hz, "));  // the recording's rate, not 99.99999999999999

  SamplePriorCsv(dir / "prior.yaml", {25, 3}, dir / "queries.csv");
  EXPECT_EQ(EvaluatePriorCsv(dir / "prior.yaml", dir / "queries.csv", dir / "result.csv"), 25);
  const CsvTable result = ReadNumericCsv(dir / "result.csv");
  ASSERT_EQ(result.header.size(), 13u);
  EXPECT_EQ(result.header[0], "log_density");
  EXPECT_EQ(result.header[4], "d_knee_angle_r");
  const LoadedPrior loaded = LoadPrior(dir / "prior.yaml");
  const ParzenPrior prior = MakeParzenPrior(loaded);
  const CsvTable queries = ReadNumericCsv(dir / "queries.csv");
  for (size_t i = 0; i < queries.NumRows(); ++i) {
    double g[12];
    EXPECT_EQ(result.rows[i][0], prior.LogDensityAndGradient(queries.rows[i].data(), g));  // full precision
    EXPECT_EQ(result.rows[i][4], g[3]);
  }
}

TEST(PriorTool, TheExecutableExitsWithTwoOnBadInputAndWritesNothing) {
  const fs::path dir = TempDir("exe");
  WriteBytes(dir / "a.csv", "hip_flexion_r,knee_angle_r\n0.1,0.2\n0.2,oops\n");
  const int bad = RunTool("legtrack-prior", "build --out " + (dir / "prior.yaml").string() + " " + (dir / "a.csv").string(),
                          dir / "err.txt");
  if (bad == -2) GTEST_SKIP() << "legtrack-prior not built";
  EXPECT_EQ(bad, kExitInputError);
  ExpectNothingWritten(dir);
  WriteWalkingCsv(dir / "walk.csv", 60.0, 2.0);
  EXPECT_EQ(RunTool("legtrack-prior", "--quiet build --out " + (dir / "prior.yaml").string() + " " +
                                          (dir / "walk.csv").string(),
                    dir / "err.txt"),
            0);
  EXPECT_TRUE(fs::exists(dir / "prior.yaml"));
  EXPECT_TRUE(fs::exists(dir / "prior.samples.csv"));
}

// --quiet is the tool's flag, yet users type it after the subcommand too.
TEST(PriorTool, QuietIsAcceptedAfterTheSubcommand) {
  const fs::path dir = TempDir("quiet_last");
  WriteWalkingCsv(dir / "walk.csv", 60.0, 2.0);
  const int code = RunTool("legtrack-prior", "build --quiet --out " + (dir / "prior.yaml").string() + " " +
                                                 (dir / "walk.csv").string(),
                           dir / "err.txt");
  if (code == -2) GTEST_SKIP() << "legtrack-prior not built";
  EXPECT_EQ(code, 0) << ReadBytes(dir / "err.txt");
  EXPECT_TRUE(fs::exists(dir / "prior.yaml"));
  EXPECT_EQ(ReadBytes(dir / "err.txt"), "");  // quiet: no info lines
  EXPECT_EQ(RunTool("legtrack-prior", "build --no-such-flag --out " + (dir / "p2.yaml").string() + " " +
                                          (dir / "walk.csv").string(),
                    dir / "err.txt"),
            kExitInputError);
}

TEST(PriorTool, HelpDescribesEveryOption) {
  const fs::path dir = TempDir("help");
  for (const char* command : {"", "build", "info", "eval", "sample"}) {
    const std::string help = ::legtrack::test::ToolStdout("legtrack-prior", std::string(command) + " --help", dir);
    if (help.empty() && !fs::exists(dir / "legtrack-prior_stderr.txt")) GTEST_SKIP() << "legtrack-prior not built";
    ASSERT_THAT(help, HasSubstr("--help")) << command;
    EXPECT_EQ(::legtrack::test::OptionsWithoutDescription(help), std::vector<std::string>{}) << command << ":\n" << help;
  }
}

// Parses `args` over `options` as the tool's main does (tests/option_flags.h).
template <typename Options>
Options FromFlags(std::vector<std::string> args, Options options = {}) {
  return test::ParseOptionFlags(std::move(args), std::move(options));
}

// info, eval and sample take declared options: their flags keep their names and the fields read
// from YAML alike.
TEST(PriorTool, CommandOptionsKeepTheirFlagsAndReadFromYaml) {
  EXPECT_TRUE(FromFlags<PriorInfoOptions>({}).leave_one_trial_out);
  EXPECT_FALSE(FromFlags<PriorInfoOptions>({"--no-leave-one-trial-out"}).leave_one_trial_out);
  const EvalPriorOptions eval = FromFlags<EvalPriorOptions>({"--search", "truncated", "--tolerance", "1e-6", "--threads", "3"});
  EXPECT_EQ(eval.density.search, DensitySearch::kTruncated);
  EXPECT_EQ(eval.density.log_density_tolerance, 1e-6);
  EXPECT_EQ(eval.num_threads, 3);
  EXPECT_EQ(FromFlags<EvalPriorOptions>({}).density.search, DensitySearch::kAuto);
  EXPECT_THAT(ErrorOf([] { FromFlags<EvalPriorOptions>({"--search", "fastest"}); }),
              HasSubstr("unknown density search 'fastest'. Use one of: auto, brute_force, truncated, block_culled"));
  EXPECT_THROW(FromFlags<EvalPriorOptions>({"--radius-margin", "2"}), CLI::ParseError);
  const SamplePriorOptions sample = FromFlags<SamplePriorOptions>({"--count", "7", "--seed", "12"});
  EXPECT_EQ(sample.count, 7);
  EXPECT_EQ(sample.seed, 12u);
  EXPECT_EQ(FromFlags<SamplePriorOptions>({}).count, 100);
  EXPECT_THAT(ErrorOf([] { FromFlags<SamplePriorOptions>({"--count", "many"}); }), HasSubstr("--count"));
  EvalPriorOptions yaml;
  ReadOptions(YamlFile::Parse("density:\n  search: block_culled\n  radius_margin: 2\nnum_threads: 2\n", "eval.yaml").RootMap(),
              &yaml);
  EXPECT_EQ(yaml.density.search, DensitySearch::kBlockCulled);
  EXPECT_EQ(yaml.density.radius_margin, 2.0);
  EXPECT_EQ(yaml.num_threads, 2);
}

// legtrack-convert writes a .mot beside the training.csv; eval takes the CSV and says so for the .mot.
TEST(PriorTool, EvalOfAnOpenSimMotionNamesTheCsvToGive) {
  const fs::path dir = TempDir("eval_mot");
  WriteWalkingCsv(dir / "walk.csv", 60.0, 2.0);
  BuildPrior(BuildOptions(dir, {dir / "walk.csv"}));
  WriteBytes(dir / "walk1.mot", "walk1\nversion=1\nendheader\ntime\tknee_angle_r\n0\t10\n");
  const std::string error = ErrorOf([&] { EvaluatePriorCsv(dir / "prior.yaml", dir / "walk1.mot", dir / "out.csv"); });
  EXPECT_THAT(error, HasSubstr((dir / "walk1.mot").string() + ": is an OpenSim motion file"));
  EXPECT_THAT(error, HasSubstr("Give the training.csv legtrack-convert writes"));
  EXPECT_FALSE(fs::exists(dir / "out.csv"));
}

}  // namespace
}  // namespace legtrack
