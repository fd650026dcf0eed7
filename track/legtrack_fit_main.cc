// legtrack-fit: fit the subject to a session; today the first pose, found from one frame's images
// (track/fit_stage.h).
//   legtrack-fit --session DIR --rig RIG.yaml --model SUBJECT.yaml --out DIR [--frame N]
//                [--posture standing|walking] [--prior PRIOR.yaml] [--cameras cam1 ...] [--config OPTIONS.yaml]
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "track/fit_stage.h"

namespace legtrack {
namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-fit: the subject's first pose from a session's images"};
  app.set_version_flag("--version", VersionString());
  bool quiet = false;
  app.add_flag("--quiet", quiet, "Only warnings and errors");
  FitRequest request;
  OptionFlags flags(&app, request);
  if (const auto code = ParseCommandLine(app, argc, argv)) return *code;
  SetLogQuiet(quiet);
  flags.ApplyTo(&request);
  const FitSummary summary = RunFit(request);
  for (const std::string& w : summary.warnings) LogWarning(w);
  LogInfo(summary.BriefReport());
  LogInfo("wrote " + request.out.string() + " (pose.yaml: legtrack-track --init " +
          (request.out / "pose.yaml").string() + ")");
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
