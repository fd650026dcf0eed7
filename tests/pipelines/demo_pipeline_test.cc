// The README's main job, pipelines/demo.yaml, exported to Snakemake and run there with two cores
// (heavy: about two minutes in Release): every stage through the same programs and hashes as
// legtrack-run (which then finds nothing to do), ending in the demo's tracking figures.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(DemoPipeline, RunsThroughSnakemakeToTheDemosFigures) {
  test::ExpectLabel({"heavy"}, "runs the demo");
  ASSERT_EQ(std::system("command -v snakemake >/dev/null"), 0) << "snakemake is missing: run scripts/install-deps.sh";
  const char* bin_env = std::getenv("LEGTRACK_BIN");
  const std::string bin = fs::absolute(bin_env ? fs::path(bin_env) : fs::path("bin")).string();
  const fs::path pipeline = fs::path(LEGTRACK_SOURCE_DIR) / "pipelines" / "demo.yaml";
  const fs::path dir = test::TempDir("demo");
  const fs::path run = dir / "run", err = dir / "err.txt", out = dir / "out.txt";
  ASSERT_EQ(test::RunTool("legtrack-run", pipeline.string() + " --export snakemake --out " + run.string() + " --bin " +
                                              bin + " >" + out.string(), err), 0) << test::ReadBytes(err);
  const std::string snakemake = "snakemake --snakefile " + (run / "Snakefile").string() + " --cores 2 --quiet >" +
                                (dir / "snakemake.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(snakemake.c_str()), 0) << test::ReadBytes(dir / "snakemake.txt");

  // legtrack-run finds every stage as it would have made it.
  ASSERT_EQ(test::RunTool("legtrack-run", pipeline.string() + " --dry-run --out " + run.string() + " --bin " + bin +
                                              " >" + out.string(), err), 0) << test::ReadBytes(err);
  EXPECT_THAT(test::ReadBytes(out), HasSubstr("0 stages would run, 20 unchanged"));

  // The demo's figures (README): the walking prior keeps the 12 joints near the truth, and without it
  // the tracker strays (hip flexion, the pelvis tilt traded against both hips).
  const YAML::Node evaluation = YAML::LoadFile((run / "evaluate" / "evaluation.yaml").string());
  std::map<std::string, double> mean;
  for (const YAML::Node& r : evaluation["runs"]) mean[r["label"].as<std::string>()] = r["mean_rmse_deg"].as<double>();
  EXPECT_LT(mean.at("prior"), 1.2);
  EXPECT_GT(mean.at("no_prior"), 2 * mean.at("prior"));
  EXPECT_TRUE(fs::exists(run / "evaluate" / "knees.png"));
  EXPECT_TRUE(fs::exists(run / "calibration_compare" / "compare.yaml"));
}

}  // namespace
}  // namespace legtrack
