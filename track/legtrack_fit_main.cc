// legtrack-fit: the subject model by one route, and with a session the first pose found for it from
// one frame's images (track/fit_stage.h).
//   legtrack-fit (--static TRIAL.c3d|.trc [--marker-set SET] [--mass KG] | --model SUBJECT.yaml |
//                 --height H [--mass KG]) [--session DIR --rig RIG.yaml [--frame N]
//                [--posture standing|walking] [--prior PRIOR.yaml] [--cameras cam1 ...]] --out DIR
//                [--config OPTIONS.yaml]
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "track/fit_stage.h"

namespace legtrack {
namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-fit: the subject model (from a static trial, a model file or a height) and its first pose in a session"};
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
  const std::string model = "--model " + (request.out / "subject.yaml").string();
  LogInfo("wrote " + request.out.string() +
          (summary.has_pose ? " (legtrack-track " + model + " --init " + (request.out / "pose.yaml").string() + ")"
                            : " (subject.yaml: legtrack-track " + model + ")"));
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
