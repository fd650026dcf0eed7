// legtrack-convert: marker recordings (TRC, C3D) -> joint angles (.mot), per-frame marker errors, their
// pictures, a comparison with reference angles, the training set and the Parzen prior. Thin: the work
// is in capture/convert_command.h; the pictures are drawn by render/chart_plot.h (legtrack-plot).
#include <CLI/CLI.hpp>

#include <iostream>

#include "capture/convert_command.h"
#include "core/cli.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "render/chart_plot.h"

namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-convert: marker recordings -> joint angles, training set and prior (Brox et al., Sec. 3)"};
  app.set_version_flag("--version", legtrack::VersionString());
  app.footer(
      "Writes into --out, per trial: <trial>.mot (joint angles in degrees for OpenSim, knee flexion positive as in "
      "Rajagopal-family models), <trial>_markers.csv (per-frame marker errors, metres), <trial>_angles.png and "
      "<trial>_marker_errors.png (drawn by legtrack-plot; the data behind each beside it as .chart.yaml), with --reference <trial>_vs_reference.csv (radians); the scaled subject "
      "<static or trial>_model.yaml / .ply (none with --model); for all trials training.csv (joint angles, radians, "
      "at --rate), prior.yaml and convert.yaml (the options as resolved). Example: legtrack-convert --out out/s1 "
      "--static s1_static.trc s1_walk1.trc s1_walk2.trc");
  std::vector<std::string> trials, statics, references;
  bool quiet = false, list_sets = false;
  app.add_option("trials", trials, "Trials (.trc, .c3d), one or more");
  app.add_option("--static", statics,
                 "Static trial for scaling: once for all trials, or once per trial in order (default: each trial "
                 "scales from its own first frame showing every landmark; a static trial fits better)")
      ->allow_extra_args(false);
  app.add_option("--reference", references,
                 "Reference angles (OpenSim .mot/.sto, degrees or radians as its inDegrees says) of a trial: once "
                 "per trial, in the trials' order. Drawn dashed on the angle picture and compared per joint "
                 "(terminal table, <trial>_vs_reference.csv)")
      ->allow_extra_args(false);
  legtrack::ConvertRequest request;
  const legtrack::OptionFlags flags(&app, request);
  app.add_flag("--list-marker-sets", list_sets, "Print the shipped marker sets and exit");
  app.add_flag("--quiet", quiet, "Print warnings and errors only");
  if (const auto code = legtrack::ParseCommandLine(app, argc, argv)) return *code;
  legtrack::SetLogQuiet(quiet);
  if (list_sets) {
    for (const legtrack::MarkerSet& s : legtrack::BuiltinMarkerSets()) std::cout << s.name << ": " << s.description << "\n";
    return 0;
  }
  flags.ApplyTo(&request);
  request.trials.assign(trials.begin(), trials.end());
  request.static_trials.assign(statics.begin(), statics.end());
  request.references.assign(references.begin(), references.end());
  request.options.draw_charts = legtrack::PlotLineCharts;
  std::cout << legtrack::RunConvertRequest(request).Table() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return legtrack::RunMain([&] { return Run(argc, argv); }); }
