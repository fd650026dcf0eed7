# The pipeline runner (docs/ARCHITECTURE.md): reads a pipeline YAML, asks each stage program for its
# options (--options-schema), and runs the programs; it links no stage, only core.
legtrack_add_library(pipeline
  SOURCES
    pipeline.cc
    pipeline_run.cc
    snakemake_export.cc
    stage_tools.cc
  PUBLIC_DEPS legtrack::core
)

legtrack_add_executable(legtrack-run
  SOURCES legtrack_run_main.cc
  DEPS legtrack::pipeline CLI11::CLI11
)

# legtrack-report (scripts/legtrack_report.py, python3 with Debian's matplotlib, yaml, numpy and PIL):
# copied into bin/ at build time and made executable, so `make build` provides it beside the tools.
set(_legtrack_report "${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/legtrack-report")
add_custom_command(OUTPUT "${_legtrack_report}"
  COMMAND "${CMAKE_COMMAND}" -E copy "${PROJECT_SOURCE_DIR}/scripts/legtrack_report.py" "${_legtrack_report}"
  COMMAND chmod 755 "${_legtrack_report}"
  DEPENDS "${PROJECT_SOURCE_DIR}/scripts/legtrack_report.py"
  COMMENT "Copying legtrack-report into bin/")
add_custom_target(legtrack_report_script ALL DEPENDS "${_legtrack_report}")
add_dependencies(legtrack_report_script legtrack_python_modules)  # its legtrack_io.py (render/)
