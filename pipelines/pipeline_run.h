// Running a planned pipeline (pipelines/pipeline.h) in a run folder: each stage instance in its own
// folder RUN/<stage>/, skipped when its hash (the program's version, its command line, its resolved
// options and its inputs' contents, a stage's output by that stage's hash) equals the one its
// folder's stamp (stage.yaml, written last, only on success) records; otherwise rerun, and with it
// everything downstream. A stage folder without a stamp (a failed or killed run) is never trusted:
// the next run replaces it. RUN/run.yaml says what the last invocation did.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "pipelines/pipeline.h"

namespace legtrack {

struct RunOptions {
  std::filesystem::path run_dir;   // required
  std::filesystem::path bin;       // the stage programs (and legtrack-report)
  int jobs = 1;                    // stages run at once (each program's threads are split among them)
  std::vector<std::string> only;   // run just these stages (forced); those they read must have run
  std::vector<std::string> from;   // run these and everything downstream (forced), keep the rest
  // Run just this stage instance when it changed (skip it otherwise), locking only it and leaving
  // run.yaml and the report alone: how an exported workflow's rules call the runner, several at once.
  std::string stage;
  bool force = false;              // rerun every selected stage even when unchanged
  bool dry_run = false;            // say what would run and why, run nothing
  bool report = true;              // write RUN/report/index.html at the end (legtrack-report)
  bool progress = true;            // a status line on a terminal (never in a log)
  // Remove the stage folders of stages the pipeline no longer has (renamed or deleted stages: their
  // stamps say legtrack-run made them), so that the report shows only this pipeline's stages.
  // Default false: they are left as they are, with a warning.
  bool prune = false;
};

struct StageOutcome {
  std::string stage;
  std::string tool;
  std::string status;  // "ran", "skipped", "failed", "not_run", "would run", "would skip"
  std::string reason;
  double seconds = 0;
  std::string command;  // with dry_run, of a stage that would run: its command line
};

struct RunSummary {
  std::vector<StageOutcome> stages;
  bool failed = false;
  std::string failure;           // the failed stage's message
  std::filesystem::path report;  // empty when none was written
  double seconds = 0;
  std::vector<std::string> stale;  // stage folders in the run folder no stage of the pipeline names
  bool pruned = false;             // and they were removed (RunOptions::prune)

  int Count(const std::string& status) const;
  std::string Table() const;
  std::string BriefReport() const;
};

// The stage's hash and the reason it would run ("" when unchanged), against its folder's stamp.
struct StageDecision {
  std::string hash;
  std::string reason;
};

// Runs (or with dry_run, plans) the pipeline. InputError before anything runs for a run folder that
// is not one, a selection naming no stage, or a stage whose inputs have not been made; a stage that
// fails ends the run (the others running finish) with RunSummary::failed.
RunSummary RunPipeline(const Pipeline& pipeline, const RunOptions& options);

namespace internal {
// A running stage in the runner's status line: "track.prior 12 s", with the program's own progress
// when it reports one through `progress_file` (core/progress.h, LEGTRACK_PROGRESS_FILE):
// "track.prior 12 s (frames 120/300 (40%) 9.8/s, 18.4 s left)".
std::string RunningStageStatus(const std::string& stage, double seconds, const std::filesystem::path& progress_file);
}  // namespace internal

}  // namespace legtrack
