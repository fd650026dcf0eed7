// The bad-input suite (issue 16): the tools given what a new user gives them by mistake. Every
// case asserts the exit code (2: the user's error; never 1, an abort or a signal, never a hang), that
// the message names the file and the place, and that nothing was left at the output location.
//
// Tables (one TEST_P each):
//   BadInput        hand-written cases per tool (cases_*.cc)
//   CorruptInput    every input of every command (commands.cc) missing, empty, a folder, garbage,
//                   truncated, another kind of file
//   OutputLocation  the output a file, a folder, under a file; a second output a folder
//   SmallDisk       the output on a read-only file system, a full one, one that fills midway
//   KilledRun       a run killed (SIGKILL) midway: nothing under the final names, and a rerun leaves
//                   only fresh outputs
//   KilledRunLeftovers  the hidden temporary a killed run leaves, met by the next run
// Inputs are made by the tools themselves once per build folder (harness.h Fixtures), copied and
// modified into each case's own folder.
// Cases known to fail on today's code are listed, with their defect, in known_failures.cc; they still
// fail (the list explains, it does not hide).
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <iterator>
#include <thread>

#include <gtest/gtest.h>

#include "tests/bad_input/cases.h"
#include "tests/test_util.h"

namespace legtrack::bad_input {
namespace {

std::string CaseName(const ::testing::TestParamInfo<Case>& info) { return info.param.name; }

class BadInput : public ::testing::TestWithParam<Case> {};
TEST_P(BadInput, FailsCleanly) { RunCase(GetParam()); }
INSTANTIATE_TEST_SUITE_P(Calibrate, BadInput, ::testing::ValuesIn(CalibrateCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Convert, BadInput, ::testing::ValuesIn(ConvertCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Model, BadInput, ::testing::ValuesIn(ModelCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Prior, BadInput, ::testing::ValuesIn(PriorCases()), CaseName);
INSTANTIATE_TEST_SUITE_P(Simulate, BadInput, ::testing::ValuesIn(SimulateCases()), CaseName);

class CorruptInput : public ::testing::TestWithParam<Case> {};
TEST_P(CorruptInput, FailsCleanly) { RunCase(GetParam()); }
INSTANTIATE_TEST_SUITE_P(All, CorruptInput, ::testing::ValuesIn(CorruptInputCases()), CaseName);

class OutputLocation : public ::testing::TestWithParam<Case> {};
TEST_P(OutputLocation, FailsCleanly) { RunCase(GetParam()); }
INSTANTIATE_TEST_SUITE_P(All, OutputLocation, ::testing::ValuesIn(OutputLocationCases()), CaseName);

// ---- small disks ----------------------------------------------------------------------------------

enum class Disk { kReadOnly, kFullAtStart, kFillsMidway };
struct DiskCase {
  std::string name;
  std::string command;  // commands.cc
  Disk disk;
};

std::vector<DiskCase> DiskCases() {
  std::vector<DiskCase> out;
  for (const Command& c : Commands()) {
    if (!c.out_folder && c.main.empty()) continue;
    if (c.name == "calibrate_compare_detections" || c.name == "model_pose_motion") continue;  // as their siblings
    out.push_back({c.name + "_read_only", c.name, Disk::kReadOnly});
    out.push_back({c.name + "_full", c.name, Disk::kFullAtStart});
    out.push_back({c.name + "_fills_midway", c.name, Disk::kFillsMidway});
  }
  return out;
}

void PrintTo(const DiskCase& c, std::ostream* os) { *os << c.name; }

class SmallDisk : public ::testing::TestWithParam<DiskCase> {};

// The output goes to {d}/disk/out, {d}/disk a tmpfs that only the tool's process tree sees
// (test::RunWithSmallFilesystem): read-only, full from the start, or half the size the outputs need
// (measured by a run on the real disk first). The tool must fail with exit 2 naming the output, and
// leave nothing on the disk (not even a temporary: the run was not killed).
TEST_P(SmallDisk, FailsCleanly) {
  const DiskCase& dc = GetParam();
  const Command& c = CommandNamed(dc.command);
  if (Fixtures().empty()) GTEST_FAIL() << "no fixtures";
  const fs::path d = test::TempDir("work");
  const fs::path log = test::TempDir("log");
  try {
    for (const Step& step : c.setup) step(d);
  } catch (const SkipCase& skip) {
    GTEST_SKIP() << skip.why;
  }
  size_t size = 1 << 20;
  if (dc.disk == Disk::kFillsMidway) {
    const fs::path ref = d / "reference";
    const Outcome o = Execute(c.tool, Arguments(c.args, d, ref / "out"), log / "reference_stderr.txt", 60);
    ASSERT_EQ(o.exit_code, 0) << "the command itself fails: " << o.stderr_text;
    const size_t need = PagesBytes(ref);
    fs::remove_all(ref);
    size = need / 2 / 4096 * 4096;
    if (size < 4096) GTEST_SKIP() << "the outputs take " << need << " bytes: no half of them to fill";
  } else if (dc.disk == Disk::kFullAtStart) {
    size = 64 * 1024;
  }
  fs::create_directories(d / "disk");
  const fs::path disk = d / "disk";
  const Listing before = Snapshot(d);
  const fs::path child_report = log / "child.txt";
  const int code = test::RunWithSmallFilesystem(disk, size, dc.disk == Disk::kReadOnly, [&] {
    if (dc.disk == Disk::kFullAtStart) {
      std::ofstream filler(disk / ".filler", std::ios::binary);
      const std::string block(4096, 'f');
      for (size_t i = 0; i < size / 4096 + 4 && filler; ++i) filler.write(block.data(), block.size());
    }
    const Outcome o = Execute(c.tool, Arguments(c.args, d, disk / "out"), log / "stderr.txt", 60);
    std::ofstream report(child_report);
    report << o.exit_code << " " << o.signal << " " << o.timed_out << " " << o.seconds << "\n";
    for (const auto& [rel, what] : Snapshot(disk)) {
      if (rel != ".filler" && what != "folder") report << rel << "\n";
    }
    return 0;
  });
  if (code == test::kNoMount) GTEST_SKIP() << "this machine does not let the test mount a small file system";
  ASSERT_EQ(code, 0);
  std::ifstream report(child_report);
  Outcome o;
  report >> o.exit_code >> o.signal >> o.timed_out >> o.seconds;
  std::vector<std::string> left;
  std::string line;
  std::getline(report, line);
  while (std::getline(report, line)) {
    if (!line.empty()) left.push_back(line);
  }
  o.stderr_text = test::ReadBytes(log / "stderr.txt");
  std::vector<std::string> problems = OutcomeProblems(o, 2, {Expand("{d}/disk", d, d)});
  for (const auto& l : left) problems.push_back("left on the small disk: " + l);
  for (const auto& change : Changes(before, Snapshot(d), {"disk"})) problems.push_back("left behind: " + change);
  Report(problems, o);
}

INSTANTIATE_TEST_SUITE_P(All, SmallDisk, ::testing::ValuesIn(DiskCases()),
                         [](const ::testing::TestParamInfo<DiskCase>& info) { return info.param.name; });


// ---- killed runs ------------------------------------------------------------------------------------

struct KillCase {
  std::string name;
  std::string tool;
  std::string args;        // the run that is killed; output at {o}
  std::string rerun_args;  // the rerun at the same {o} (e.g. a smaller job: stale outputs would show)
  std::vector<Step> setup;
  double fraction = 0.5;       // killed at this fraction of a clean run's time (see at_first_output)
  bool over_existing = false;  // a complete run of rerun_args is at {o} before the killed run
  // Below the run's folder: what may stay after the kill (complete files a rerun checks and reuses:
  // calibrate's detection folder, README "the detections are cached").
  std::vector<std::string> allow = {};
  // Killed as soon as anything appears at the output (its writing phase) instead: for jobs that write
  // everything at their end.
  bool at_first_output = false;
};

std::vector<Step> KillModel() {
  return {Copy("in/model.yaml", "model/model.yaml"), Copy("in/model.ply", "model/model.ply")};
}

std::vector<KillCase> KillCases() {
  const std::string pose = "--quiet pose --model {d}/in/model.yaml --motion walking --out {o} --every 3 --cycles ";
  const std::string calibrate =
      "--quiet --target {d}/in/target.yaml --images {d}/in/images --out {o}/rig.yaml --no-cache ";
  const std::vector<Step> calibrate_in = {Copy("in/target.yaml", "session/calibration/cube.yaml"), Images("in/images")};
  // Three long trials: killed in the second, the first one's outputs would be written already were
  // they not held back to the end.
  std::vector<Step> convert_in = {Copy("in/static.trc", "session/markers/static.trc")};
  for (const char* trial : {"walk1", "walk2", "walk3"}) {
    convert_in.push_back(Edited(std::string("in/long/") + trial + ".trc", "session/markers/motion.trc",
                                [](const std::string& trc) {
                                  const int frames = 800 * 11;  // the fixture's 11 frames, 800 times
                                  return SetCell(3, '\t', 2, std::to_string(frames))(SetCell(
                                      3, '\t', 7, std::to_string(frames))(TileRows(6, '\t', 800, 1.0 / 120)(trc)));
                                }));
    convert_in.push_back(Copy(std::string("in/short/") + trial + ".trc", "session/markers/motion.trc"));
  }
  const std::string convert = "--quiet --no-prior --out {o} --static {d}/in/static.trc --static {d}/in/static.trc "
                              "--static {d}/in/static.trc ";
  const std::vector<Step> prior_in = {Edited("in/long/angles.csv", "pose/angles.csv", TileRows(1, ',', 300, 1.0 / 60)),
                                      Copy("in/short/angles.csv", "pose/angles.csv")};
  std::vector<KillCase> k;
  k.push_back({"simulate", "legtrack-simulate", "--quiet --preset small --frames 4 --out {o}",
               "--quiet --preset small --frames 1 --out {o}", {}});
  k.push_back({"simulate_overwrite_over_a_session", "legtrack-simulate",
               "--quiet --overwrite --preset small --frames 4 --out {o}",
               "--quiet --overwrite --preset small --frames 1 --out {o}", {}, 0.5, true});
  k.push_back({"model_pose", "legtrack-model", pose + "12", pose + "1", KillModel()});
  k.push_back({"model_pose_over_earlier_poses", "legtrack-model", pose + "12", pose + "1", KillModel(), 0.5, true});
  k.push_back({"make_target_cube", "legtrack-calibrate", "make-target cube --quiet --dpi 200 --out {o}/cube.yaml",
               "make-target cube --quiet --dpi 60 --out {o}/cube.yaml", {}, 0, false, {}, /*at_first_output=*/true});
  k.push_back({"calibrate", "legtrack-calibrate", calibrate + "--decimation 1 --refinement edgelines", calibrate,
               calibrate_in, 0.5, false, {"out/rig_detections/"}});
  k.push_back({"convert", "legtrack-convert", convert + "{d}/in/long/walk1.trc {d}/in/long/walk2.trc {d}/in/long/walk3.trc",
               convert + "{d}/in/short/walk1.trc {d}/in/short/walk2.trc {d}/in/short/walk3.trc", convert_in, 0, false,
               {}, /*at_first_output=*/true});
  k.push_back({"prior_build", "legtrack-prior", "--quiet build --out {o}/prior.yaml {d}/in/long/angles.csv",
               "--quiet build --out {o}/prior.yaml {d}/in/short/angles.csv", prior_in, 0.4});
  return k;
}

void PrintTo(const KillCase& c, std::ostream* os) { *os << c.name; }

class KilledRun : public ::testing::TestWithParam<KillCase> {};

// The job runs once on its own (its time, and the files a clean run of the rerun makes), then again,
// killed (SIGKILL) midway, then the rerun at the same place. After the kill nothing may be under the
// final names (or, over an earlier complete run, that run's files unchanged); only hidden temporaries
// and "<out>.partial" may be new. After the rerun the output is exactly what a clean rerun makes.
TEST_P(KilledRun, LeavesNothingARerunTrusts) {
  const KillCase& kc = GetParam();
  if (Fixtures().empty()) GTEST_FAIL() << "no fixtures";
  const fs::path d = test::TempDir("work");
  const fs::path log = test::TempDir("log");
  for (const Step& step : kc.setup) step(d);
  std::vector<std::string> problems;
  // A clean run of the killed job (its time), and of the rerun (its files).
  const Outcome clean = Execute(kc.tool, Arguments(kc.args, d, d / "clean" / "out"), log / "clean.txt", 120);
  ASSERT_EQ(clean.exit_code, 0) << clean.stderr_text;
  const Outcome clean_rerun =
      Execute(kc.tool, Arguments(kc.rerun_args, d, d / "clean_rerun" / "out"), log / "clean_rerun.txt", 120);
  ASSERT_EQ(clean_rerun.exit_code, 0) << clean_rerun.stderr_text;
  const std::vector<std::string> fresh = FilesBelow(d / "clean_rerun");
  std::vector<std::string> killed_names;
  for (const auto& f : FilesBelow(d / "clean")) killed_names.push_back(f);

  const fs::path run = d / "run";
  const fs::path out = run / "out";
  // Killed at kc.fraction of the clean run's time; a machine under changing load can run the job
  // faster than the clean run was, so a job that ends before its kill is run again (from the same
  // start) with half the delay, up to three times.
  Listing before;
  bool active = false, exited = false;
  int status = 0;
  double fraction = kc.fraction;
  for (int attempt = 0; attempt < 3; ++attempt, fraction *= 0.5) {
    fs::remove_all(run);
    fs::create_directories(run);
    if (kc.over_existing) {
      const Outcome first = Execute(kc.tool, Arguments(kc.rerun_args, d, out), log / "first.txt", 120);
      ASSERT_EQ(first.exit_code, 0) << first.stderr_text;
    }
    before = Snapshot(run);
    const pid_t pid = Start(kc.tool, Arguments(kc.args, d, out), log / "killed.txt");
    const auto start = std::chrono::steady_clock::now();
    active = false;
    exited = false;
    while (true) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!active) active = Snapshot(run) != before;
      if (kc.at_first_output ? active : t >= fraction * clean.seconds) break;
      if (t > 3 * clean.seconds + 5) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!exited) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      if (!active) std::cout << "(no output had appeared when the job was killed)\n";
      break;
    }
    std::cout << "(the job ended before its kill at " << fraction << " of the clean run's time: again)\n";
  }
  if (exited) {
    problems.push_back("the job ended (status " + std::to_string(status) + ") before it could be killed, three times: make it longer");
  }
  const Listing after_kill = Snapshot(run);
  for (const auto& change : Changes(before, after_kill, kc.allow)) {
    const std::string rel = change.substr(change.find(' ') + 1);
    const std::string name = fs::path(rel).filename().string();
    const std::string top = rel.substr(0, rel.find('/'));
    const bool hidden = !name.empty() && name[0] == '.';
    const bool staging = top.size() > 8 && top.compare(top.size() - 8, 8, ".partial") == 0;
    if (hidden || staging) continue;
    problems.push_back("after the kill: " + change + (kc.over_existing ? " (the earlier run's outputs must stay)" : ""));
  }
  // The rerun.
  const Outcome rerun = Execute(kc.tool, Arguments(kc.rerun_args, d, out), log / "rerun.txt", 120);
  if (rerun.exit_code != 0) {
    problems.push_back("the rerun failed: exit " + std::to_string(rerun.exit_code) + ": " + rerun.stderr_text);
  } else {
    const std::vector<std::string> have = FilesBelow(run);
    std::vector<std::string> stale, missing;
    std::set_difference(have.begin(), have.end(), fresh.begin(), fresh.end(), std::back_inserter(stale));
    std::set_difference(fresh.begin(), fresh.end(), have.begin(), have.end(), std::back_inserter(missing));
    for (const auto& s : stale) problems.push_back("after the rerun, not made by a clean rerun: " + s);
    for (const auto& m : missing) problems.push_back("after the rerun, missing: " + m);
  }
  Outcome shown = rerun;
  shown.stderr_text = "(killed run) " + test::ReadBytes(log / "killed.txt") + "\n(rerun) " + rerun.stderr_text;
  Report(problems, shown);
}

INSTANTIATE_TEST_SUITE_P(All, KilledRun, ::testing::ValuesIn(KillCases()),
                         [](const ::testing::TestParamInfo<KillCase>& info) { return info.param.name; });

// ---- what a killed run leaves, met by the next run ---------------------------------------------------

// A killed run may leave hidden temporaries (".<name>.tmp.<pid>.<n>", AtomicFileWriter); the next run
// at the same place must not keep them (nor trust them). Planted here, as a run killed while writing
// leaves them (the pid one no process has), so that the check does not depend on when a kill lands.
struct LeftoverCase {
  std::string name;
  std::string command;  // commands.cc, a file output
  std::string file;     // the output in {o} whose temporary is left
};

std::vector<LeftoverCase> LeftoverCases() {
  return {{"model_generic_mesh", "model_generic", "model.ply"},
          {"prior_build_samples", "prior_build", "prior.samples.csv"},
          {"prior_sample", "prior_sample", "samples.csv"},
          {"calibrate_rig", "calibrate_detections", "rig.yaml"},
          {"make_target_cube_face", "make_target_cube", "cube_px.png"},
          {"convert_mot", "convert_static", "motion.mot"}};
}

void PrintTo(const LeftoverCase& c, std::ostream* os) { *os << c.name; }

class KilledRunLeftovers : public ::testing::TestWithParam<LeftoverCase> {};

TEST_P(KilledRunLeftovers, AreNotKeptByTheNextRun) {
  const LeftoverCase& lc = GetParam();
  const Command& c = CommandNamed(lc.command);
  if (Fixtures().empty()) GTEST_FAIL() << "no fixtures";
  const fs::path d = test::TempDir("work");
  const fs::path log = test::TempDir("log");
  for (const Step& step : c.setup) step(d);
  const Outcome clean = Execute(c.tool, Arguments(c.args, d, d / "clean" / "out"), log / "clean.txt", 60);
  ASSERT_EQ(clean.exit_code, 0) << clean.stderr_text;
  const fs::path out = d / "run" / "out";
  // pid 4194303: the largest Linux allows, practically never a live process.
  const std::string left = "." + lc.file + ".tmp.4194303.0";
  WriteBytesTo(out / left, test::ReadBytes(d / "clean" / "out" / lc.file).substr(0, 100));
  const Outcome rerun = Execute(c.tool, Arguments(c.args, d, out), log / "rerun.txt", 60);
  std::vector<std::string> problems = OutcomeProblems(rerun, 0, {});
  std::vector<std::string> fresh = FilesBelow(d / "clean"), have = FilesBelow(d / "run");
  std::vector<std::string> stale;
  std::set_difference(have.begin(), have.end(), fresh.begin(), fresh.end(), std::back_inserter(stale));
  for (const auto& f : stale) problems.push_back("after the run, not made by a clean run: " + f);
  Report(problems, rerun);
}

INSTANTIATE_TEST_SUITE_P(All, KilledRunLeftovers, ::testing::ValuesIn(LeftoverCases()),
                         [](const ::testing::TestParamInfo<LeftoverCase>& info) { return info.param.name; });

}  // namespace
}  // namespace legtrack::bad_input
