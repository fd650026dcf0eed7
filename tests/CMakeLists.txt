# Tests mirror the library folders.
add_subdirectory(core)
add_subdirectory(render)
add_subdirectory(calib)
add_subdirectory(model)
add_subdirectory(prior)
add_subdirectory(capture)
add_subdirectory(sim)
add_subdirectory(track)
add_subdirectory(bad_input)
add_subdirectory(pipelines)

# docs/ARCHITECTURE.md's layer table against the targets CMake builds (the list written by
# legtrack_write_target_list): every target named exists, every library is named, none links upward.
legtrack_add_script_test(Architecture.LayerTableMatchesTheBuiltTargets
  "${PROJECT_SOURCE_DIR}/scripts/check_architecture.py"
  "${PROJECT_SOURCE_DIR}/docs/ARCHITECTURE.md" "${CMAKE_BINARY_DIR}/targets.txt")
# scripts/compare_outputs.py (two demo runs compared) on trees the test makes itself.
legtrack_add_script_test(CompareOutputs.FindsExactlyTheDifferencesBetweenTwoRuns
  "${CMAKE_CURRENT_SOURCE_DIR}/scripts/compare_outputs_test.py" "${PROJECT_SOURCE_DIR}/scripts"
  "${CMAKE_BINARY_DIR}/test-tmp/compare_outputs_test")
# Every link to a section of a page (the headers' "Method: docs/METHODS.md#<anchor>" pointers, the
# pages' [text](PAGE.md#anchor) links) names a heading that exists.
legtrack_add_script_test(Docs.SectionLinksNameExistingHeadings
  "${PROJECT_SOURCE_DIR}/scripts/check_doc_links.py" "${PROJECT_SOURCE_DIR}")
