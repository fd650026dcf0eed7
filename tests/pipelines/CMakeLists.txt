# legtrack-run on small pipelines of the quick stage programs: every case runs tools.
legtrack_add_test(pipeline_test
  SOURCES
    pipeline_test.cc
  DEPS legtrack::core yaml-cpp
  LABEL e2e
)
