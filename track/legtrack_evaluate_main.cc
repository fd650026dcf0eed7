// legtrack-evaluate: tracked runs against a reference motion (per-joint errors, pelvis errors, the
// lag, the loss of track, the paper's figure 5). Thin: the work is in track/evaluate.h; the pictures
// are drawn by render/chart_plot.h (legtrack-plot).
#include <CLI/CLI.hpp>

#include <iostream>

#include "core/cli.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "render/chart_plot.h"
#include "track/evaluate.h"

namespace {

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-evaluate: tracked joint angles against a reference (RMSE, bias, loss of track, figure 5)"};
  app.set_version_flag("--version", legtrack::VersionString());
  app.footer(
      "Writes into --out: evaluation.md (a table per run: per joint RMSE, max, bias, offset-removed RMSE in degrees, "
      "the mean, pelvis errors, the lag, the loss of track), evaluation.csv (one row per run x joint), "
      "errors_<label>.csv (per-frame errors), knees.png (both knees, the reference against every run), "
      "errors_<label>.png (drawn by legtrack-plot; the data behind each beside it as .chart.yaml) and evaluation.yaml (program version, options, inputs, figures). Example: "
      "legtrack-evaluate --tracked prior=out/track --tracked no_prior=out/track_np --reference "
      "session/truth/angles.csv --out out/eval");
  std::vector<std::string> tracked;
  bool quiet = false, no_pictures = false;
  app.add_option("--tracked", tracked,
                 "A tracked run: the tracker's output folder (angles.csv, diagnostics.csv) or an angles CSV / .mot, "
                 "as [LABEL=]PATH (label: the folder's name or file's stem); once per run")
      ->allow_extra_args(false);
  legtrack::EvaluateRequest request;
  const legtrack::OptionFlags flags(&app, request);
  app.add_flag("--no-pictures", no_pictures, "Write no PNG pictures");
  app.add_flag("--quiet", quiet, "Print warnings and errors only");
  if (const auto code = legtrack::ParseCommandLine(app, argc, argv)) return *code;
  legtrack::SetLogQuiet(quiet);
  flags.ApplyTo(&request);
  for (const std::string& t : tracked) request.tracked.push_back(legtrack::ParseTrackedRun(t));
  if (!no_pictures) request.draw_charts = legtrack::PlotLineCharts;
  const legtrack::EvaluationSummary summary = legtrack::Evaluate(request);
  if (!quiet) std::cout << summary.Table() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return legtrack::RunMain([&] { return Run(argc, argv); }); }
