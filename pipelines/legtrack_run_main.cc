// legtrack-run: a YAML pipeline from calibration to results, rerunning only what changed
// (pipelines/pipeline.h for the file, pipelines/pipeline_run.h for the reruns).
//   legtrack-run PIPELINE.yaml [--out RUN_DIR] [--jobs N] [--only STAGE]... [--from STAGE]... [--force]
//                [--dry-run] [--no-report] [--prune] [--bin DIR]
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <iostream>

#include "core/cli.h"
#include "core/log.h"
#include "core/option_cli.h"
#include "core/process.h"
#include "core/text.h"
#include "pipelines/pipeline.h"
#include "pipelines/pipeline_run.h"
#include "pipelines/snakemake_export.h"
#include "core/atomic_file.h"
#include "core/error.h"

namespace legtrack {
namespace {

// The folder of this executable: the stage programs are built beside it.
std::filesystem::path OwnFolder() {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  return error ? std::filesystem::current_path() : self.parent_path();
}

int Run(int argc, char** argv) {
  CLI::App app{"legtrack-run: run a YAML pipeline of legtrack stages, rerunning only what changed"};
  app.set_version_flag("--version", VersionString());
  app.footer(
      "Each stage runs in its own folder RUN_DIR/<stage>/ (its outputs, log.txt, and stage.yaml: the hash of its "
      "program version, command line, options and inputs). An unchanged stage is skipped; a changed one reruns with "
      "everything downstream of it. RUN_DIR/run.yaml says what ran and why; RUN_DIR/report/index.html shows the "
      "results. Example: legtrack-run pipelines/demo.yaml --out out/demo");
  std::string pipeline_file;
  RunOptions options;
  std::string out;
  std::string bin;
  bool no_report = false;
  app.add_option("pipeline", pipeline_file, "The pipeline YAML")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out, "Run folder (default: runs/<the pipeline's name>)");
  app.add_option("--jobs,-j", options.jobs, "Stages run at once (their programs share the cores)")->capture_default_str();
  app.add_option("--only", options.only, "Run only this stage (or every item of it), even if unchanged; repeatable")
      ->allow_extra_args(false);
  app.add_option("--from", options.from, "Run this stage and everything downstream of it, even if unchanged; repeatable")
      ->allow_extra_args(false);
  app.add_flag("--force", options.force, "Rerun every stage, changed or not");
  app.add_flag("--dry-run,-n", options.dry_run, "Print what would run and why; run nothing");
  app.add_flag("--no-report", no_report, "Do not write the report");
  app.add_flag("--prune", options.prune,
               "Remove the stage folders of stages the pipeline no longer has (left, with a warning, without it)");
  app.add_option("--bin", bin, "Folder of the legtrack programs (default: this program's)");
  app.add_option("--stage", options.stage,
                 "Run just this stage instance when it changed (how an exported workflow's rules call legtrack-run)");
  std::string export_format;
  app.add_option("--export", export_format,
                 "Write the pipeline as a workflow for another runner instead of running it: snakemake "
                 "(RUN_DIR/Snakefile; then snakemake --snakefile RUN_DIR/Snakefile --cores N)")
      ->check(CLI::IsMember({"snakemake"}));
  if (const auto code = ParseCommandLine(app, argc, argv)) return *code;
  options.report = !no_report;
  options.bin = bin.empty() ? OwnFolder() : std::filesystem::path(bin);
  const Pipeline pipeline = LoadPipeline(pipeline_file, options.bin);
  options.run_dir = out.empty() ? std::filesystem::path("runs") / pipeline.name : std::filesystem::path(out);
  if (!export_format.empty()) {
    const std::filesystem::path run = std::filesystem::absolute(options.run_dir).lexically_normal();
    if (std::filesystem::exists(run) && !std::filesystem::is_empty(run) && !std::filesystem::exists(run / ".legtrack-run")) {
      ThrowInputError(run.string(), "the folder holds files legtrack-run did not make", "Give an empty or new folder with --out");
    }
    std::filesystem::create_directories(run / kSnakemakeDoneFolder);
    WriteFileAtomically(run / kSnakefileName, SnakemakeWorkflow(pipeline, run, options.bin, OwnFolder() / "legtrack-run"));
    std::cout << "wrote " << (run / kSnakefileName).string() << ": run it with snakemake --snakefile "
              << (run / kSnakefileName).string() << " --cores N\n";
    return 0;
  }
  ForwardTerminationToChildren();
  const RunSummary summary = RunPipeline(pipeline, options);
  for (const StageOutcome& o : summary.stages) {
    if (!o.command.empty()) std::cout << o.stage << ": " << o.command << "\n";
  }
  if (summary.pruned) {
    std::cout << "removed the stage folders of stages the pipeline no longer has: " << Join(summary.stale, ", ") << "\n";
  } else if (!summary.stale.empty()) {
    LogWarning("stage folders of stages the pipeline no longer has, left as they are (--prune removes them): " +
               Join(summary.stale, ", "));
  }
  std::cout << "\n" << summary.Table();
  std::cout << pipeline.name << ": " << summary.BriefReport() << "\n";
  if (summary.failed) {
    LogError(summary.failure);
    LogError("fix it and run the same command again: finished stages are kept, the failed one reruns");
    return kExitFailure;
  }
  if (!options.dry_run && options.stage.empty()) {
    std::cout << "run folder: " << std::filesystem::absolute(options.run_dir).lexically_normal().string() << "\n";
    if (!summary.report.empty()) std::cout << "report: " << summary.report.string() << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Run(argc, argv); });
}
