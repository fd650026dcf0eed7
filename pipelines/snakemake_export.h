// A pipeline as a Snakemake workflow (`legtrack-run PIPELINE --out RUN --export snakemake`), for a lab
// that runs hundreds of trials on a cluster through Snakemake's executors (Slurm and others). One
// rule per stage instance; each rule calls `legtrack-run --stage <instance>`, so it runs the same
// program with the same options into the same folder and stamp, and is skipped by the same hash. The
// rules' inputs are the pipeline file, the stage's files from outside and the producers' rules, so
// Snakemake's own change detection (file times) starts a rule whenever its stage may have changed,
// and the hash then decides.
#pragma once

#include <filesystem>
#include <string>

#include "pipelines/pipeline.h"

namespace legtrack {

// The Snakefile's text. `run_dir`, `bin` (the stage programs) and `runner` (legtrack-run) are
// written as absolute paths.
std::string SnakemakeWorkflow(const Pipeline& pipeline, const std::filesystem::path& run_dir,
                              const std::filesystem::path& bin, const std::filesystem::path& runner);

// Where the export goes and what marks a finished rule (inside the run folder).
inline constexpr const char* kSnakefileName = "Snakefile";
inline constexpr const char* kSnakemakeDoneFolder = ".legtrack-run/snakemake";

}  // namespace legtrack
