// legtrack-simulate: write a whole synthetic lab session (images, rig, session.yaml, ground truth,
// markers, scan, calibration cube) from a scenario YAML or a built-in preset.
//   legtrack-simulate --preset noise25 --out sessions/noise25
//   legtrack-simulate --scenario my_scenario.yaml [--frames 60] [--size 640x480] [--seed 3] --out DIR
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/option_cli.h"
#include "core/log.h"
#include "core/text.h"
#include "sim/scenario.h"
#include "sim/session_simulator.h"

namespace legtrack {
namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-simulate: synthetic multi-view lab sessions with ground truth"};
  app.set_version_flag("--version", VersionString());
  std::string scenario_path, preset, out;
  ScenarioOverrides overrides;
  bool quiet = false;
  bool overwrite = false;
  std::uint64_t seed = 0;
  auto* scenario_option = app.add_option("--scenario", scenario_path, "Scenario YAML (see sim/scenario.h)")->check(CLI::ExistingFile);
  auto* preset_option = app.add_option("--preset", preset, "Built-in scenario: " + Join(ScenarioPresetNames()));
  scenario_option->excludes(preset_option);
  int frames = 0, threads = 0;
  auto* frames_option = app.add_option("--frames", frames, "Number of frames (overrides the scenario)");
  app.add_option("--size", overrides.image_size, "Image size WIDTHxHEIGHT of the generated rig, e.g. 640x480");
  auto* seed_option = app.add_option("--seed", seed, "Random seed (overrides the scenario)");
  auto* threads_option = app.add_option("--threads", threads, "Worker threads (0: all cores)");
  app.add_option("--out", out, "Session folder to write")->required();
  app.add_flag("--overwrite", overwrite, "Replace an existing session folder");
  app.add_flag("--quiet", quiet, "Only warnings and errors");
  AddOptionSchemaFlag(&app);
  if (const auto code = ParseCommandLine(app, argc, argv)) return *code;
  SetLogQuiet(quiet);
  if (scenario_path.empty() && preset.empty()) ThrowInputError("command line", "give --scenario FILE or --preset NAME");
  ScenarioOptions scenario = scenario_path.empty() ? ScenarioForPreset(StringToScenarioPreset(preset, "--preset"))
                                                   : ReadScenario(scenario_path);
  // Given values are checked, not taken for "unset": --frames 0 is an error, not the scenario's frames.
  if (frames_option->count() > 0) overrides.num_frames = frames;
  if (threads_option->count() > 0) overrides.num_threads = threads;
  overrides.has_seed = seed_option->count() > 0;
  overrides.random_seed = seed;
  ApplyOverrides(overrides, &scenario);
  SimulateRunOptions run;
  run.overwrite = overwrite;
  const SimulationSummary summary = SimulateSession(scenario, out, run);
  LogInfo(summary.BriefReport());
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
