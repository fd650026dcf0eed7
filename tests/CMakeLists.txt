# Tests mirror the library folders.
add_subdirectory(core)
add_subdirectory(render)
add_subdirectory(calib)
add_subdirectory(model)
add_subdirectory(prior)
add_subdirectory(capture)
add_subdirectory(sim)
add_subdirectory(bad_input)

# docs/ARCHITECTURE.md's layer table against the targets CMake builds (the list written by
# legtrack_write_target_list): every target named exists, every library is named, none links upward.
add_test(NAME Architecture.LayerTableMatchesTheBuiltTargets
  COMMAND "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/scripts/check_architecture.py"
          "${PROJECT_SOURCE_DIR}/docs/ARCHITECTURE.md" "${CMAKE_BINARY_DIR}/targets.txt")
math(EXPR _architecture_timeout "${_legtrack_timeout_unit} * ${LEGTRACK_TEST_TIMEOUT_SCALE}")
set_tests_properties(Architecture.LayerTableMatchesTheBuiltTargets PROPERTIES
  LABELS unit TIMEOUT ${_architecture_timeout})
