#include "prior/training_set.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>

#include "core/cli.h"
#include "core/csv.h"
#include "core/data_dir.h"
#include "core/error.h"
#include "core/joints.h"
#include "core/opensim_storage.h"
#include "prior/kernel_width.h"
#include "prior/prior_file.h"
#include "prior/prior_tool.h"
#include "prior/synthetic.h"
#include "tests/cli_help.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;
using ::legtrack::test::ErrorOf;
using ::legtrack::test::ReadBytes;
using ::legtrack::test::RunTool;

using ::testing::HasSubstr;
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
  EXPECT_THAT(info, HasSubstr(", 100 Hz, "));  // the recording's rate, not 99.99999999999999

  SamplePriorCsv(dir / "prior.yaml", 25, 3, dir / "queries.csv");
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
