# legtrack-run on small pipelines of the quick stage programs: every case runs tools.
legtrack_add_test(pipeline_test
  SOURCES
    pipeline_test.cc
  DEPS legtrack::core yaml-cpp
  LABEL e2e
)

# The demo pipeline through Snakemake (heavy: about two minutes in Release).
legtrack_add_test(demo_pipeline_test
  SOURCES
    demo_pipeline_test.cc
  DEPS legtrack::core yaml-cpp
  LABEL heavy
)
target_compile_definitions(demo_pipeline_test PRIVATE LEGTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
