// legtrack-run on small pipelines of the quick stage programs (models, posed motions, a prior): what
// reruns after a change and why, an untouched rerun, a killed run resumed, a failed stage, the
// selection flags, and every malformed-file case with its place in the file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>

#include "pipelines/pipeline_run.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// The stages: a subject and a generic model, one posed walk per item of `walks`, a prior from both
// walks, and the prior's density of walk a and of a file from outside the run.
std::string SmallPipeline(const std::string& sigma_rule = "max_nearest_neighbor", int seed_b = 2) {
  return "legtrack_pipeline: 1\n"
         "name: small\n"
         "sets:\n"
         "  walks:\n"
         "    a: {seed: 1}\n"
         "    b: {seed: " + std::to_string(seed_b) + "}\n"
         "stages:\n"
         "  subject: {tool: model measured, flags: {height: 1.7, mass: 65}}\n"
         "  generic: {tool: model generic}\n"
         "  walk:\n"
         "    tool: model pose\n"
         "    foreach: walks\n"
         "    inputs: {model: \"${subject}/subject.yaml\"}\n"
         "    flags: {motion: walking, cycles: 1, seed: \"${item.seed}\", every: 1000, no-picture: true}\n"
         "  prior:\n"
         "    tool: prior build\n"
         "    inputs: {args: [\"${walk}/angles.csv\"]}\n"
         "    options: {sigma_rule: " + sigma_rule + "}\n"
         "  score:\n"
         "    tool: prior eval\n"
         "    inputs: {args: [\"${prior}/prior.yaml\", \"${walk.a}/angles.csv\"]}\n"
         "  score_outside:\n"
         "    tool: prior eval\n"
         "    inputs: {args: [\"${prior}/prior.yaml\", outside.csv]}\n";
}

struct RunResult {
  int exit_code = 0;
  std::string stderr_text;
  std::string stdout_text;
  std::map<std::string, std::pair<std::string, std::string>> stages;  // status, reason (run.yaml)
};

class PipelineRun : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::TempDir("pipeline");
    run_ = dir_ / "run";
    Write(SmallPipeline());
  }

  void Write(const std::string& text) { test::WriteBytes(dir_ / "p.yaml", text); }

  static std::string Bin() {
    const char* bin = std::getenv("LEGTRACK_BIN");
    return fs::absolute(bin ? fs::path(bin) : fs::path("bin")).string();
  }

  RunResult Run(const std::string& flags = "") {
    RunResult r;
    const fs::path err = dir_ / "stderr.txt", out = dir_ / "stdout.txt";
    r.exit_code = test::RunTool("legtrack-run", (dir_ / "p.yaml").string() + " --out " + run_.string() +
                                                    " --no-report --bin " + Bin() + " " + flags + " >" + out.string(),
                                err);
    r.stderr_text = test::ReadBytes(err);
    r.stdout_text = test::ReadBytes(out);
    if (fs::exists(run_ / "run.yaml") && r.stdout_text.find("would run") == std::string::npos) {
      for (const YAML::Node& s : YAML::LoadFile((run_ / "run.yaml").string())["stages"]) {
        r.stages[s["stage"].as<std::string>()] = {s["status"].as<std::string>(), s["reason"].as<std::string>()};
      }
    }
    return r;
  }

  // The stages with `status` in the last run.yaml.
  static std::vector<std::string> With(const RunResult& r, const std::string& status) {
    std::vector<std::string> out;
    for (const auto& [name, s] : r.stages) {
      if (s.first == status) out.push_back(name);
    }
    return out;
  }

  // The pipeline run in the background in a process group of its own (setsid), so that a test can
  // kill the runner and its stage programs together; the group's id (the runner's pid).
  pid_t StartInItsOwnProcessGroup() {
    const fs::path pid_file = dir_ / "pid";
    const std::string command = "setsid " + Bin() + "/legtrack-run " + (dir_ / "p.yaml").string() + " --out " +
                                run_.string() + " --no-report --bin " + Bin() + " >" + (dir_ / "killed.txt").string() +
                                " 2>&1 & echo $! >" + pid_file.string();
    test::ExpectLabel({"e2e"}, "runs a tool");
    EXPECT_EQ(std::system(command.c_str()), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return std::stoi(test::ReadBytes(pid_file));
  }

  fs::path dir_, run_;
};

using Names = std::vector<std::string>;

// The line of `text` that starts with `start`.
std::string LineOf(const std::string& text, const std::string& start) {
  const size_t at = text.find("\n" + start);
  if (at == std::string::npos) return "";
  return text.substr(at + 1, text.find('\n', at + 1) - at - 1);
}

TEST_F(PipelineRun, AnUntouchedRerunRunsNothingAndAChangeRerunsExactlyWhatDependsOnIt) {
  test::WriteBytes(dir_ / "outside.csv", "");
  // A walk's angles as the outside file (its columns are what the prior reads).
  RunResult first = Run();
  ASSERT_EQ(first.exit_code, 1) << first.stderr_text;  // outside.csv is empty: that stage fails
  EXPECT_THAT(first.stderr_text, HasSubstr("stage score_outside (legtrack-prior eval) failed"));
  EXPECT_EQ(first.stages.at("score_outside").first, "failed");
  fs::copy_file(run_ / "walk.a" / "angles.csv", dir_ / "outside.csv", fs::copy_options::overwrite_existing);

  // Fixed: only the failed stage runs again.
  RunResult fixed = Run();
  ASSERT_EQ(fixed.exit_code, 0) << fixed.stderr_text;
  EXPECT_EQ(With(fixed, "ran"), Names{"score_outside"});
  EXPECT_EQ(fixed.stages.at("score_outside").second, "no earlier run");
  for (const std::string s : {"subject", "generic", "walk.a", "walk.b", "prior", "score", "score_outside"}) {
    const YAML::Node stamp = YAML::LoadFile((run_ / s / "stage.yaml").string());
    EXPECT_EQ(stamp["stage"].as<std::string>(), s);
    EXPECT_EQ(stamp["hash"].as<std::string>().size(), 64u);
    EXPECT_TRUE(fs::exists(run_ / s / "log.txt")) << s;
  }
  EXPECT_TRUE(fs::exists(run_ / "prior" / "prior.yaml"));
  EXPECT_TRUE(fs::exists(run_ / "score" / "eval.csv"));

  // Untouched: nothing runs.
  RunResult again = Run();
  ASSERT_EQ(again.exit_code, 0) << again.stderr_text;
  EXPECT_EQ(With(again, "ran"), Names{});
  EXPECT_EQ(With(again, "skipped").size(), 7u);

  // An option of the prior: the prior and the two scores rerun, and say why.
  Write(SmallPipeline("silverman"));
  RunResult options = Run();
  ASSERT_EQ(options.exit_code, 0) << options.stderr_text;
  EXPECT_EQ(With(options, "ran"), (Names{"prior", "score", "score_outside"}));
  EXPECT_EQ(options.stages.at("prior").second, "its options changed");
  EXPECT_EQ(options.stages.at("score").second, "its input from prior changed");
  EXPECT_THAT(test::ReadBytes(run_ / "prior" / "options.yaml"), HasSubstr("sigma_rule: silverman"));

  // A flag of one item: that walk, the prior and the scores; walk a is kept.
  Write(SmallPipeline("silverman", 3));
  RunResult item = Run();
  ASSERT_EQ(item.exit_code, 0) << item.stderr_text;
  EXPECT_EQ(With(item, "ran"), (Names{"prior", "score", "score_outside", "walk.b"}));
  EXPECT_EQ(item.stages.at("walk.b").second, "its command line changed");

  // A file from outside the run, changed: only the stage reading it.
  test::WriteBytes(dir_ / "outside.csv", test::ReadBytes(run_ / "walk.b" / "angles.csv"));
  RunResult outside = Run();
  ASSERT_EQ(outside.exit_code, 0) << outside.stderr_text;
  EXPECT_EQ(With(outside, "ran"), Names{"score_outside"});
  EXPECT_THAT(outside.stages.at("score_outside").second, HasSubstr("outside.csv changed"));

  // --dry-run says the same without running; --only and --from force their stages.
  test::WriteBytes(dir_ / "outside.csv", test::ReadBytes(run_ / "walk.a" / "angles.csv"));
  RunResult dry = Run("--dry-run");
  ASSERT_EQ(dry.exit_code, 0) << dry.stderr_text;
  EXPECT_THAT(LineOf(dry.stdout_text, "score_outside "), HasSubstr("would run"));
  EXPECT_THAT(LineOf(dry.stdout_text, "score_outside "), HasSubstr("outside.csv changed"));
  EXPECT_THAT(LineOf(dry.stdout_text, "prior "), HasSubstr("would skip"));
  EXPECT_EQ(test::ReadBytes(run_ / "walk.a" / "angles.csv"), test::ReadBytes(dir_ / "outside.csv"));
  RunResult only = Run("--only walk");
  ASSERT_EQ(only.exit_code, 0) << only.stderr_text;
  EXPECT_EQ(With(only, "ran"), (Names{"walk.a", "walk.b"}));
  EXPECT_EQ(only.stages.at("walk.a").second, "--only");
  EXPECT_EQ(only.stages.at("score_outside").first, "not_run");  // changed, but not selected
  RunResult from = Run("--from prior");
  ASSERT_EQ(from.exit_code, 0) << from.stderr_text;
  EXPECT_EQ(With(from, "ran"), (Names{"prior", "score", "score_outside"}));
  EXPECT_EQ(With(from, "not_run"), (Names{"generic", "subject", "walk.a", "walk.b"}));
}

TEST_F(PipelineRun, ParallelStagesGiveWhatOneAtATimeGives) {
  test::WriteBytes(dir_ / "outside.csv", "");
  Write(SmallPipeline().substr(0, SmallPipeline().find("  score_outside:")));
  ASSERT_EQ(Run("--jobs 2").exit_code, 0);
  std::map<std::string, std::string> parallel;
  for (const std::string s : {"subject", "generic", "walk.a", "walk.b", "prior", "score"}) {
    parallel[s] = YAML::LoadFile((run_ / s / "stage.yaml").string())["hash"].as<std::string>();
  }
  const std::string parallel_eval = test::ReadBytes(run_ / "score" / "eval.csv");
  fs::remove_all(run_);
  ASSERT_EQ(Run("--jobs 1").exit_code, 0);
  for (const auto& [s, hash] : parallel) {
    EXPECT_EQ(YAML::LoadFile((run_ / s / "stage.yaml").string())["hash"].as<std::string>(), hash) << s;
  }
  EXPECT_EQ(test::ReadBytes(run_ / "score" / "eval.csv"), parallel_eval);
}

// The runner and its stage killed together (SIGKILL to the process group) while a long stage runs:
// that stage's folder has no stamp, and the next run reruns it (and what follows), keeps the rest.
TEST_F(PipelineRun, AKilledRunResumesWithTheStageItWasIn) {
  Write("legtrack_pipeline: 1\nname: long\nstages:\n"
        "  subject: {tool: model measured, flags: {height: 1.7, mass: 65}}\n"
        "  long_walk:\n"
        "    tool: model pose\n"
        "    inputs: {model: \"${subject}/subject.yaml\"}\n"
        "    flags: {motion: walking, cycles: 25, every: 1, no-picture: true}\n"
        "  prior:\n"
        "    tool: prior build\n"
        "    inputs: {args: [\"${long_walk}/angles.csv\"]}\n");
  const pid_t pid = StartInItsOwnProcessGroup();
  const auto start = std::chrono::steady_clock::now();
  // The runner's log of the stage appears when it starts (the program writes into long_walk.partial).
  while (!fs::exists(run_ / ".legtrack-run" / "long_walk" / "log.txt") &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(kill(-pid, SIGKILL), 0) << "the run ended before it could be killed";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(fs::exists(run_ / "subject" / "stage.yaml"));
  EXPECT_FALSE(fs::exists(run_ / "long_walk" / "stage.yaml"));
  EXPECT_FALSE(fs::exists(run_ / "prior"));

  const RunResult resumed = Run();
  ASSERT_EQ(resumed.exit_code, 0) << resumed.stderr_text;
  EXPECT_EQ(resumed.stages.at("subject").first, "skipped");
  EXPECT_EQ(resumed.stages.at("long_walk").first, "ran");
  EXPECT_EQ(resumed.stages.at("long_walk").second, "no earlier run");
  EXPECT_EQ(resumed.stages.at("prior").first, "ran");
  EXPECT_TRUE(fs::exists(run_ / "prior" / "prior.yaml"));
  EXPECT_FALSE(fs::exists(run_ / "long_walk.partial"));
}

// A tracking stage killed mid-session (the runner and the tracker together) is continued, not
// restarted: the rerun passes legtrack-track --resume (its journal in track.partial), so the frames
// tracked before the kill are taken over, and the stamp's command stays the plain one.
TEST_F(PipelineRun, AKilledTrackingStageResumesFromItsLastFrame) {
  Write("legtrack_pipeline: 1\nname: resume\nstages:\n"
        "  session: {tool: simulate, flags: {preset: small, frames: 60}}\n"
        "  track:\n"
        "    tool: track\n"
        "    options:\n"
        "      session: \"${session}\"\n"
        "      rig: \"${session}/rig.yaml\"\n"
        "      model: \"${session}/truth/subject.yaml\"\n"
        "      init: \"${session}/truth/angles.csv\"\n"
        "      overlay_every: 0\n"
        "      overlay_video: false\n"
        "    flags: {no-prior: true}\n");
  const pid_t pid = StartInItsOwnProcessGroup();
  // Killed once the journal holds 10 frames.
  const fs::path journal = run_ / "track.partial" / "journal.csv";
  auto journal_lines = [&] {
    std::ifstream in(journal);
    int n = 0;
    for (std::string line; std::getline(in, line);) ++n;
    return n;
  };
  const auto start = std::chrono::steady_clock::now();
  while (journal_lines() < 11 && std::chrono::steady_clock::now() - start < std::chrono::seconds(120)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(kill(-pid, SIGKILL), 0) << "the run ended before it could be killed";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_FALSE(fs::exists(run_ / "track" / "stage.yaml"));
  const int journaled = journal_lines() - 1;  // its header
  ASSERT_GE(journaled, 10);
  ASSERT_LT(journaled, 60) << "the tracker finished before the kill";

  const RunResult dry = Run("--dry-run");
  EXPECT_THAT(LineOf(dry.stdout_text, "track "), HasSubstr("would run"));
  EXPECT_THAT(LineOf(dry.stdout_text, "track "), HasSubstr("resumes its interrupted run"));
  EXPECT_THAT(dry.stdout_text, HasSubstr(" --resume")) << "the command it would run";
  const RunResult resumed = Run();
  ASSERT_EQ(resumed.exit_code, 0) << resumed.stderr_text;
  EXPECT_EQ(resumed.stages.at("session").first, "skipped");
  EXPECT_EQ(resumed.stages.at("track").first, "ran");
  EXPECT_THAT(resumed.stages.at("track").second, HasSubstr("resumes its interrupted run"));
  const YAML::Node track = YAML::LoadFile((run_ / "track" / "track.yaml").string());
  EXPECT_EQ(track["summary"]["frames"].as<int>(), 60);
  EXPECT_GE(track["summary"]["resumed_frames"].as<int>(), journaled - 1);
  const std::string stamp = test::ReadBytes(run_ / "track" / "stage.yaml");
  EXPECT_EQ(stamp.find("--resume"), std::string::npos) << stamp;
  EXPECT_FALSE(fs::exists(run_ / "track.partial"));
  // Done: an untouched rerun runs nothing, and a forced one starts afresh.
  EXPECT_EQ(Run().stages.at("track").first, "skipped");
}

// A stage dropped from the pipeline leaves its folder, with a warning that names it; --prune removes
// it (its stamp says the runner made it), and never a folder without a stamp.
TEST_F(PipelineRun, AStageDroppedFromThePipelineIsWarnedOfAndPrunedOnRequest) {
  Write("legtrack_pipeline: 1\nname: prune\nstages:\n"
        "  subject: {tool: model measured, flags: {height: 1.7, mass: 65}}\n"
        "  generic: {tool: model generic}\n");
  ASSERT_EQ(Run().exit_code, 0);
  ASSERT_TRUE(fs::exists(run_ / "generic" / "stage.yaml"));
  fs::create_directories(run_ / "notes");
  test::WriteBytes(run_ / "notes" / "mine.txt", "the lab's own notes\n");
  Write("legtrack_pipeline: 1\nname: prune\nstages:\n"
        "  subject: {tool: model measured, flags: {height: 1.7, mass: 65}}\n");
  const RunResult kept = Run();
  ASSERT_EQ(kept.exit_code, 0) << kept.stderr_text;
  EXPECT_THAT(kept.stderr_text, HasSubstr("no longer has, left as they are (--prune removes them): generic"));
  EXPECT_TRUE(fs::exists(run_ / "generic" / "stage.yaml"));
  const RunResult pruned = Run("--prune");
  ASSERT_EQ(pruned.exit_code, 0) << pruned.stderr_text;
  EXPECT_THAT(pruned.stdout_text, HasSubstr("removed the stage folders of stages the pipeline no longer has: generic"));
  EXPECT_FALSE(fs::exists(run_ / "generic"));
  EXPECT_EQ(pruned.stages.at("subject").first, "skipped");
  EXPECT_EQ(test::ReadBytes(run_ / "notes" / "mine.txt"), "the lab's own notes\n");
  EXPECT_EQ(Run("--prune").stderr_text.find("no longer has"), std::string::npos);
}

TEST_F(PipelineRun, AFolderItDidNotMakeIsNeverUsedOrDeleted) {
  test::WriteBytes(dir_ / "outside.csv", "");
  fs::create_directories(run_);
  test::WriteBytes(run_ / "mine.txt", "a user's file");
  const RunResult r = Run();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.stderr_text, HasSubstr("holds files legtrack-run did not make"));
  EXPECT_EQ(test::ReadBytes(run_ / "mine.txt"), "a user's file");
}

// Every kind of mistake in a pipeline file: reported with its place before anything runs, all of a
// file's problems at once.
TEST_F(PipelineRun, MalformedPipelinesAreReportedWithTheirPlaceAndNothingRuns) {
  struct Case {
    std::string name, text, expected_place, expected;
  };
  const std::string head = "legtrack_pipeline: 1\nname: bad\n";
  const std::string subject = "  subject: {tool: model measured, flags: {height: 1.7, mass: 65}}\n";
  const std::vector<Case> cases = {
      {"unknown top key", head + "stage:\n" + subject, "p.yaml:3:1", "unknown key 'stage'"},
      {"unknown stage key", head + "stages:\n  subject: {tool: model measured, flag: {height: 1.7}}\n", "p.yaml:4:35",
       "unknown key 'stages.subject.flag'"},
      {"unknown tool", head + "stages:\n  s: {tool: model fit}\n", "p.yaml:4:7", "unknown tool 'model fit'"},
      {"wrong type", head + "stages:\n" + subject + "  prior:\n    tool: prior build\n    inputs: {args: [\"${subject}/subject.yaml\"]}\n    options: {fixed_sigma: wide}\n",
       "p.yaml:8:15", "fixed_sigma"},
      {"unknown option", head + "stages:\n" + subject + "  prior:\n    tool: prior build\n    options: {sigma: 0.1}\n",
       "p.yaml:7:15", "unknown key 'stages.prior.options.sigma'"},
      {"unknown choice", head + "stages:\n" + subject + "  prior:\n    tool: prior build\n    options: {sigma_rule: widest}\n",
       "p.yaml:7:15", "unknown sigma_rule 'widest'"},
      {"unknown flag", head + "stages:\n  subject: {tool: model measured, flags: {hieght: 1.7}}\n", "p.yaml:4:43",
       "legtrack-model measured has no flag --hieght"},
      {"missing input", head + "stages:\n  prior: {tool: prior build, inputs: {args: [nowhere.csv]}}\n", "p.yaml:4:39",
       "nowhere.csv (args) does not exist"},
      {"no such stage", head + "stages:\n  prior: {tool: prior build, inputs: {args: [\"${walks}/angles.csv\"]}}\n",
       "p.yaml:4:39", "no stage named 'walks' produces it"},
      {"output no stage writes", head + "stages:\n" + subject + "  prior: {tool: prior build, inputs: {args: [\"${subject}/angles.csv\"]}}\n",
       "p.yaml:5:39", "stage 'subject' (legtrack-model measured) does not write 'angles.csv'"},
      {"unknown set", head + "stages:\n  subject: {tool: model measured, foreach: people}\n", "p.yaml:4:35", "no set named 'people'"},
      {"item without foreach", head + "stages:\n  subject: {tool: model measured, flags: {name: \"${item}\"}}\n", "p.yaml:4:3",
       "uses ${item} in a stage without `foreach`"},
      {"the output set by hand", head + "stages:\n" + subject + "  fit: {tool: fit, options: {model: \"${subject}/subject.yaml\", out: x}}\n",
       "p.yaml:5:64", "legtrack-run sets the output itself"},
      {"a switch with a value", head + "stages:\n  walk: {tool: model pose, flags: {no-picture: often}}\n", "p.yaml:4:36",
       "--no-picture is a switch"},
      {"a cycle", head + "stages:\n  a: {tool: model measured, after: [b]}\n  b: {tool: model measured, after: [a]}\n", "p.yaml:4:3",
       "wait for each other in a cycle"},
      {"not a pipeline", "name: x\nstages: {}\n", "p.yaml", "legtrack_pipeline"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Write(c.text);
    const RunResult r = Run();
    EXPECT_EQ(r.exit_code, 2) << r.stderr_text;
    EXPECT_THAT(r.stderr_text, HasSubstr(c.expected_place));
    EXPECT_THAT(r.stderr_text, HasSubstr(c.expected));
    EXPECT_FALSE(fs::exists(run_)) << "the run folder was made";
  }
  // Several problems: all of them at once.
  Write(head + "stages:\n  a: {tool: model measured, flags: {hieght: 1}}\n  b: {tool: prior build, inputs: {args: [no.csv]}}\n");
  const RunResult both = Run();
  EXPECT_THAT(both.stderr_text, HasSubstr("2 problems in"));
  EXPECT_THAT(both.stderr_text, HasSubstr("--hieght"));
  EXPECT_THAT(both.stderr_text, HasSubstr("no.csv"));
}

// The same stages through Snakemake: the exported workflow runs every stage with the same programs,
// options and hashes (legtrack-run then finds nothing to do), its outputs equal a runner's run; after
// a change of options Snakemake starts every rule and only the changed stage runs again.
TEST_F(PipelineRun, TheSnakemakeExportRunsTheSameStagesWithTheSameHashes) {
  test::ExpectLabel({"e2e"}, "runs a tool");
  ASSERT_EQ(std::system("command -v snakemake >/dev/null"), 0) << "snakemake is missing: run scripts/install-deps.sh";
  test::WriteBytes(dir_ / "outside.csv", "");
  auto small = [](const std::string& rule) {
    const std::string text = SmallPipeline(rule);
    return text.substr(0, text.find("  score_outside:"));
  };
  Write(small("max_nearest_neighbor"));
  const fs::path reference = dir_ / "by_runner";
  const fs::path err = dir_ / "err.txt";
  ASSERT_EQ(test::RunTool("legtrack-run", (dir_ / "p.yaml").string() + " --no-report --out " + reference.string() +
                                              " --bin " + Bin() + " >/dev/null", err), 0) << test::ReadBytes(err);
  ASSERT_EQ(test::RunTool("legtrack-run", (dir_ / "p.yaml").string() + " --export snakemake --out " + run_.string() +
                                              " --bin " + Bin() + " >/dev/null", err), 0) << test::ReadBytes(err);
  const std::string snakemake = "snakemake --snakefile " + (run_ / "Snakefile").string() + " --cores 2 --quiet >" +
                                (dir_ / "snakemake.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(snakemake.c_str()), 0) << test::ReadBytes(dir_ / "snakemake.txt");
  const std::vector<std::string> stages = {"subject", "generic", "walk.a", "walk.b", "prior", "score"};
  std::map<std::string, std::string> started, hash;
  for (const std::string& s : stages) {
    const YAML::Node stamp = YAML::LoadFile((run_ / s / "stage.yaml").string());
    hash[s] = stamp["hash"].as<std::string>();
    EXPECT_EQ(hash[s], YAML::LoadFile((reference / s / "stage.yaml").string())["hash"].as<std::string>()) << s;
    started[s] = stamp["started"].as<std::string>();
  }
  // The same bytes, but for the run folder's name (the prior records where its recordings were).
  std::string prior = test::ReadBytes(run_ / "prior" / "prior.yaml");
  for (size_t at = prior.find(run_.string()); at != std::string::npos; at = prior.find(run_.string(), at)) {
    prior.replace(at, run_.string().size(), reference.string());
  }
  EXPECT_EQ(prior, test::ReadBytes(reference / "prior" / "prior.yaml"));
  EXPECT_EQ(test::ReadBytes(run_ / "score" / "eval.csv"), test::ReadBytes(reference / "score" / "eval.csv"));
  const RunResult after = Run("--dry-run");
  EXPECT_THAT(after.stdout_text, HasSubstr("0 stages would run, 6 unchanged")) << after.stdout_text;

  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // a later modification time for Snakemake
  Write(small("silverman"));
  ASSERT_EQ(std::system(snakemake.c_str()), 0) << test::ReadBytes(dir_ / "snakemake.txt");
  for (const std::string& s : stages) {
    const YAML::Node stamp = YAML::LoadFile((run_ / s / "stage.yaml").string());
    if (s == "prior" || s == "score") {
      EXPECT_NE(stamp["hash"].as<std::string>(), hash[s]) << s << " did not run again";
    } else {
      EXPECT_EQ(stamp["hash"].as<std::string>(), hash[s]) << s;
      EXPECT_EQ(stamp["started"].as<std::string>(), started[s]) << s << " ran again";
    }
  }
  EXPECT_THAT(test::ReadBytes(run_ / "prior" / "options.yaml"), HasSubstr("sigma_rule: silverman"));
}

// The pipelines the project ships plan without a problem: the demo and the paper's experiments as they
// are, the lab template over the data layout it documents (empty files standing in for a lab's).
TEST_F(PipelineRun, TheShippedPipelinesAreValid) {
  const fs::path pipelines = fs::path(LEGTRACK_SOURCE_DIR) / "pipelines";
  const fs::path err = dir_ / "err.txt", out = dir_ / "out.txt";
  auto dry = [&](const fs::path& file) {
    const int code = test::RunTool("legtrack-run", file.string() + " --dry-run --out " + (dir_ / "never").string() +
                                                       " --bin " + Bin() + " >" + out.string(), err);
    EXPECT_EQ(code, 0) << file << ": " << test::ReadBytes(err);
    EXPECT_FALSE(fs::exists(dir_ / "never"));
    return test::ReadBytes(out);
  };
  EXPECT_THAT(dry(pipelines / "demo.yaml"), HasSubstr("demo: 20 stages would run, 0 unchanged"));
  EXPECT_THAT(dry(pipelines / "paper.yaml"), HasSubstr("paper: 29 stages would run, 0 unchanged"));

  // The lab template where its documented files are missing: only those, each once, are the problems.
  const fs::path lab = dir_ / "lab";
  fs::create_directories(lab);
  fs::copy_file(pipelines / "lab.yaml", lab / "lab.yaml");
  ASSERT_EQ(test::RunTool("legtrack-run", (lab / "lab.yaml").string() + " --dry-run --bin " + Bin(), err), 2);
  const std::string missing = test::ReadBytes(err);
  EXPECT_THAT(missing, HasSubstr("5 problems in"));  // both sessions' folders
  for (const std::string f : {"calibration/target.yaml", "markers/walk1.c3d", "markers/static.c3d", "sessions/walk_01"}) {
    EXPECT_THAT(missing, HasSubstr((lab / f).string() + " (")) << f;
  }
  for (const std::string f : {"calibration/target.yaml", "markers/static.c3d", "markers/walk1.c3d", "markers/walk2.c3d",
                              "sessions/walk_01/session.yaml", "sessions/walk_02/session.yaml"}) {
    fs::create_directories((lab / f).parent_path());
    test::WriteBytes(lab / f, "");
  }
  fs::create_directories(lab / "calibration" / "images" / "cam1");
  EXPECT_THAT(dry(lab / "lab.yaml"), HasSubstr("lab: 8 stages would run, 0 unchanged"));
}

// One of the three ways labs use a pipeline: the prior rebuilt from new marker recordings. Adding a
// recording (shared Plug-in Gait trials) to the convert stage reruns convert and what reads its prior;
// the rest (here the subject model, standing for the calibration and the fit) is kept.
TEST_F(PipelineRun, ANewMarkerRecordingRebuildsThePriorAndKeepsTheRest) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::string first = (mocap / "vicon_pig_flatFoot" / "PiG_Motion3_FF.c3d").string();
  const std::string first_static = (mocap / "vicon_pig_flatFoot" / "PiG_Calibration3_FF.c3d").string();
  const std::string second = (mocap / "vicon_pig_BELT_C" / "PiG_Motion-FlatFoot-Full.c3d").string();
  const std::string second_static = (mocap / "vicon_pig_BELT_C" / "PiG_Calibration-FlatFoot-Full.c3d").string();
  auto pipeline = [](const std::string& trials, const std::string& statics) {
    return "legtrack_pipeline: 1\nname: reprior\nstages:\n"
           "  subject: {tool: model measured, flags: {height: 1.7, mass: 65}}\n"
           "  convert:\n    tool: convert\n    inputs: {args: [" + trials + "], static: [" + statics + "]}\n"
           "    options: {pictures: false}\n"
           "  score:\n    tool: prior eval\n    inputs: {args: [\"${convert}/prior.yaml\", \"${convert}/training.csv\"]}\n";
  };
  Write(pipeline(first, first_static));
  const RunResult one = Run();
  ASSERT_EQ(one.exit_code, 0) << one.stderr_text;
  const int samples_one = YAML::LoadFile((run_ / "convert" / "prior.yaml").string())["num_samples"].as<int>();

  Write(pipeline(first + ", " + second, first_static + ", " + second_static));
  const RunResult two = Run();
  ASSERT_EQ(two.exit_code, 0) << two.stderr_text;
  EXPECT_EQ(With(two, "ran"), (Names{"convert", "score"}));
  EXPECT_EQ(With(two, "skipped"), Names{"subject"});
  EXPECT_EQ(two.stages.at("score").second, "its input from convert changed");
  const YAML::Node prior = YAML::LoadFile((run_ / "convert" / "prior.yaml").string());
  EXPECT_EQ(prior["recordings"].size(), 2u);
  EXPECT_GT(prior["num_samples"].as<int>(), samples_one);
}

// The status line's entry for a running stage: its time, and the program's own progress once it has
// written its progress file (core/progress.h; Progress.WritesItsStatusToTheProgressFileWithoutATerminal).
TEST(RunnerStatus, ShowsAStagesOwnProgressBesideItsTime) {
  const fs::path file = test::OutputPath("progress.txt");
  EXPECT_EQ(internal::RunningStageStatus("track.prior", 12.4, file), "track.prior 12 s");
  test::WriteBytes(file, "frames 120/300 (40%) 9.8/s, 18.4 s left\n");
  EXPECT_EQ(internal::RunningStageStatus("track.prior", 12.4, file),
            "track.prior 12 s (frames 120/300 (40%) 9.8/s, 18.4 s left)");
  test::WriteBytes(file, "");
  EXPECT_EQ(internal::RunningStageStatus("track.prior", 12.4, file), "track.prior 12 s");
}

}  // namespace
}  // namespace legtrack
