# The pipeline runner (docs/ARCHITECTURE.md): reads a pipeline YAML, asks each stage program for its
# options (--options-schema), and runs the programs; it links no stage, only core.
legtrack_add_library(pipeline
  SOURCES
    pipeline.cc
    pipeline_run.cc
    process.cc
    snakemake_export.cc
    stage_tools.cc
  PUBLIC_DEPS legtrack::core
)

legtrack_add_executable(legtrack-run
  SOURCES legtrack_run_main.cc
  DEPS legtrack::pipeline CLI11::CLI11
)
