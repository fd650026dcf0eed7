// legtrack-track: track the legs through a session's frames (track/track_stage.h).
//   legtrack-track --session DIR --rig RIG.yaml --model SUBJECT.yaml --prior PRIOR.yaml --init POSE --out DIR
//                  [--no-prior] [--frames A:B] [--cameras cam1 cam2 ...] [--resume] [--config OPTIONS.yaml]
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "track/track_stage.h"

namespace legtrack {
namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-track: the prior-constrained multi-view leg tracker"};
  app.set_version_flag("--version", VersionString());
  bool quiet = false;
  app.add_flag("--quiet", quiet, "Only warnings and errors");
  TrackRequest request;
  OptionFlags flags(&app, request);
  if (const auto code = ParseCommandLine(app, argc, argv)) return *code;
  SetLogQuiet(quiet);
  flags.ApplyTo(&request);
  const TrackSummary summary = RunTrack(request);
  // The first warnings here, all of them in warnings.txt.
  constexpr size_t kShown = 8;
  for (size_t i = 0; i < summary.warnings.size() && i < kShown; ++i) LogWarning(summary.warnings[i]);
  if (summary.warnings.size() > kShown) {
    LogWarning("... " + std::to_string(summary.warnings.size() - kShown) + " more in " +
               (request.out / "warnings.txt").string());
  }
  LogInfo(summary.BriefReport());
  if (summary.stopped) {
    LogInfo("stopped as asked; " + request.out.string() + ".partial holds the frames so far: run again with --resume");
  } else {
    LogInfo("wrote " + request.out.string());
  }
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
