// legtrack-prior: build, inspect, evaluate and sample the Parzen pose prior. Thin: the work is in
// prior/prior_tool.h.
#include <CLI/CLI.hpp>

#include <iostream>

#include "core/cli.h"
#include "core/error.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "prior/prior_tool.h"
#include "core/text.h"

namespace {

int Run(int argc, char** argv) {
  using legtrack::ThrowInputError;
  CLI::App app{"legtrack-prior: the Parzen pose prior (Brox et al., Section 3)"};
  app.set_version_flag("--version", legtrack::VersionString());
  app.require_subcommand(1);
  // The tool's own flags (--quiet ...) also after the subcommand, where a user types them last.
  app.fallthrough();
  bool quiet = false;
  app.add_flag("--quiet", quiet, "Print warnings and errors only");

  legtrack::BuildPriorOptions build;
  std::vector<std::string> inputs;
  std::string out;
  CLI::App* build_cmd = app.add_subcommand("build", "Angle files (.csv, .mot, .sto) -> PRIOR.yaml + samples CSV");
  build_cmd->add_option("files", inputs, "Angle files, one trial each")->required();
  build_cmd->add_option("--out", out, "Prior file to write (YAML)")->required();
  legtrack::OptionFlags build_flags(build_cmd, build);

  std::string prior_path;
  legtrack::PriorInfoOptions info;
  CLI::App* info_cmd = app.add_subcommand("info", "Print N, rate, sigma by each rule, NN statistics, ranges");
  info_cmd->add_option("prior", prior_path, "Prior file (YAML)")->required();
  legtrack::OptionFlags info_flags(info_cmd, info);

  std::string queries;
  legtrack::EvalPriorOptions eval;
  CLI::App* eval_cmd = app.add_subcommand("eval", "Query CSV -> log_density and d_<joint> CSV");
  eval_cmd->add_option("prior", prior_path, "Prior file (YAML)")->required();
  eval_cmd->add_option("queries", queries, "CSV with the prior's joint columns (radians)")->required();
  eval_cmd->add_option("--out", out, "Result CSV")->required();
  legtrack::OptionFlags eval_flags(eval_cmd, eval);

  legtrack::SamplePriorOptions sample;
  CLI::App* sample_cmd = app.add_subcommand("sample", "Draw poses from the density");
  sample_cmd->add_option("prior", prior_path, "Prior file (YAML)")->required();
  sample_cmd->add_option("--out", out, "CSV to write (the prior's joint columns, radians)")->required();
  legtrack::OptionFlags sample_flags(sample_cmd, sample);

  if (const auto code = legtrack::ParseCommandLine(app, argc, argv)) return *code;
  legtrack::SetLogQuiet(quiet);

  if (*build_cmd) {
    build_flags.ApplyTo(&build);
    for (const auto& f : inputs) build.inputs.emplace_back(f);
    build.out = out;
    const legtrack::BuildPriorSummary summary = legtrack::BuildPrior(build);
    legtrack::LogInfo(summary.BriefReport() + "; wrote " + out);
  } else if (*info_cmd) {
    info_flags.ApplyTo(&info);
    std::cout << legtrack::PriorInfoReport(prior_path, info);
  } else if (*eval_cmd) {
    eval_flags.ApplyTo(&eval);
    const int n = legtrack::EvaluatePriorCsv(prior_path, queries, out, eval);
    legtrack::LogInfo("evaluated " + legtrack::CountOf(n, "query", "queries") + "; wrote " + out);
  } else if (*sample_cmd) {
    sample_flags.ApplyTo(&sample);
    legtrack::SamplePriorCsv(prior_path, sample, out);
    legtrack::LogInfo("drew " + legtrack::CountOf(sample.count, "pose") + "; wrote " + out);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return Run(argc, argv); });
}
