# legtrack-run on small pipelines of the quick stage programs: every case runs tools.
legtrack_add_test(pipeline_test
  SOURCES
    pipeline_test.cc
  DEPS legtrack::pipeline legtrack::core yaml-cpp
  LABEL e2e
  REAL_DATA "PipelineRun.ANewMarkerRecordingRebuildsThePriorAndKeepsTheRest"
)
target_compile_definitions(pipeline_test PRIVATE LEGTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The demo pipeline through Snakemake (heavy: about two minutes in Release).
legtrack_add_test(demo_pipeline_test
  SOURCES
    demo_pipeline_test.cc
  DEPS legtrack::core yaml-cpp
  LABEL heavy
)
target_compile_definitions(demo_pipeline_test PRIVATE LEGTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# legtrack-report (scripts/legtrack_report.py) on run folders the test makes: labelled e2e (they run
# the built tools; `page` simulates, calibrates, fits, tracks and evaluates a 6-frame session and opens
# the page in headless Chromium, about 20 s in Release).
math(EXPR _report_timeout "300 * ${LEGTRACK_TEST_TIMEOUT_SCALE}")
foreach(_case IN ITEMS page:PageOfATrackedRunLoadsEveryPictureInChromium
                       not_a_run:RefusesAFolderThatIsNotARun
                       broken_stamps:RefusesMalformedStampsNamingTheLineAndKeepsTheEarlierPage
                       missing_stages:SaysInEachSectionWhatIsMissing)
  string(REPLACE ":" ";" _parts "${_case}")
  list(GET _parts 0 _arg)
  list(GET _parts 1 _name)
  add_test(NAME Report.${_name}
    COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/report_test.py" ${_arg}
            "${CMAKE_BINARY_DIR}/bin" "${CMAKE_BINARY_DIR}/test-tmp/report_test/${_arg}")
  set_tests_properties(Report.${_name} PROPERTIES LABELS e2e TIMEOUT ${_report_timeout})
endforeach()
