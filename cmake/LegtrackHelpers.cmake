# Small helpers so that every library, executable and test is declared the same way.
#
#   legtrack_add_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
#     -> static library target legtrack_<name>, alias legtrack::<name>, include root = source root
#   legtrack_add_executable(<name> SOURCES ... [DEPS ...])      -> build/bin/<name>
#   legtrack_add_test(<name> SOURCES ... [DEPS ...])            -> GoogleTest executable, one ctest per case
#
# Precompiled headers (LEGTRACK_PCH, default ON): parsing Eigen, GoogleTest and the standard library
# took 2-4 s of every translation unit's compile; libraries and tests each share one precompiled
# header of those third-party headers (no project header, so editing the project never rebuilds
# it), compiled once per build folder by the targets legtrack_pch_library / legtrack_pch_test.
option(LEGTRACK_PCH "Precompile the third-party headers (Eigen, GoogleTest, std) shared by the project" ON)

set(LEGTRACK_PCH_STD_HEADERS
  <algorithm> <array> <cmath> <cstdint> <filesystem> <functional> <limits> <map> <memory> <optional>
  <set> <sstream> <string> <vector>)

# One PCH per kind: `library` (position-independent code, like the libraries) or `test`.
function(_legtrack_pch_target kind out_var)
  set(pch_target legtrack_pch_${kind})
  if(NOT TARGET ${pch_target})
    set(dummy "${PROJECT_BINARY_DIR}/legtrack_pch_${kind}.cc")
    if(NOT EXISTS "${dummy}")
      file(WRITE "${dummy}" "// Compiles the precompiled header of cmake/LegtrackHelpers.cmake.\n")
    endif()
    add_library(${pch_target} OBJECT "${dummy}")
    if(kind STREQUAL "library")
      set_target_properties(${pch_target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
      target_link_libraries(${pch_target} PRIVATE Eigen3::Eigen)
      target_precompile_headers(${pch_target} PRIVATE <Eigen/Core> <Eigen/Geometry> ${LEGTRACK_PCH_STD_HEADERS})
    else()
      target_link_libraries(${pch_target} PRIVATE Eigen3::Eigen GTest::gtest GTest::gmock)
      target_precompile_headers(${pch_target} PRIVATE <gtest/gtest.h> <gmock/gmock.h> <Eigen/Core> <Eigen/Geometry>
                                ${LEGTRACK_PCH_STD_HEADERS})
    endif()
  endif()
  set(${out_var} ${pch_target} PARENT_SCOPE)
endfunction()

function(_legtrack_use_pch target kind)
  if(LEGTRACK_PCH)
    _legtrack_pch_target(${kind} pch_target)
    target_precompile_headers(${target} REUSE_FROM ${pch_target})
  endif()
endfunction()

function(legtrack_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(legtrack_${name} STATIC ${ARG_SOURCES})
  add_library(legtrack::${name} ALIAS legtrack_${name})
  target_include_directories(legtrack_${name} PUBLIC "${PROJECT_SOURCE_DIR}")
  target_link_libraries(legtrack_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(legtrack_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  _legtrack_use_pch(legtrack_${name} library)
  set_property(GLOBAL APPEND PROPERTY LEGTRACK_TARGETS legtrack_${name})
endfunction()

function(legtrack_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  set_property(GLOBAL APPEND PROPERTY LEGTRACK_TARGETS ${name})
endfunction()

# Writes ${CMAKE_BINARY_DIR}/targets.txt at generate time, for scripts/check_architecture.py: one line
# per library and executable made by the helpers above, tab separated:
#   library|executable  <name: legtrack::<x> for a library>  <folder>  <direct link dependencies>
# (the dependencies, public and private, space separated, as given to target_link_libraries).
# Call it once, after every folder is added.
function(legtrack_write_target_list)
  get_property(targets GLOBAL PROPERTY LEGTRACK_TARGETS)
  set(content "")
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    get_target_property(dir ${target} SOURCE_DIR)
    file(RELATIVE_PATH folder "${PROJECT_SOURCE_DIR}" "${dir}")
    if(type STREQUAL "EXECUTABLE")
      set(kind executable)
      set(shown ${target})
    else()
      set(kind library)
      string(REGEX REPLACE "^legtrack_" "legtrack::" shown ${target})
    endif()
    string(APPEND content
      "${kind}\t${shown}\t${folder}\t$<JOIN:$<TARGET_PROPERTY:${target},LINK_LIBRARIES>, >\n")
  endforeach()
  file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/targets.txt" CONTENT "${content}")
endfunction()

# Every test case carries one ctest label, and a timeout from it (a hang fails, it never blocks CI):
#   unit       the default: library code on data the test makes itself; `make test-fast` runs these
#   e2e        runs a built tool, or writes a whole session or calibration through the library
#   real_data  reads ../shared/data (skipped, naming the folder, where it is absent)
#   heavy      minutes under the sanitizers; `make test-asan` leaves them out
# LABEL: the label of every case of the executable (default unit). E2E / REAL_DATA: GoogleTest
# filters ("Suite.*:Suite.Case") of the cases that are e2e / real_data instead (real_data wins).
# Each case sees its label in LEGTRACK_TEST_LABEL: tests/test_util.h fails a unit case that runs a
# tool, and any case not labelled real_data that reads the shared data, so the lists stay true.
set(LEGTRACK_TEST_TIMEOUT_SCALE 1 CACHE STRING "Multiplies every test's timeout (the sanitizer build sets 4)")
if(LEGTRACK_SANITIZE)
  set_property(CACHE LEGTRACK_TEST_TIMEOUT_SCALE PROPERTY VALUE 4)
endif()
set(_legtrack_timeout_unit 120)
set(_legtrack_timeout_e2e 300)
set(_legtrack_timeout_real_data 600)
set(_legtrack_timeout_heavy 1200)

function(_legtrack_discover name label filter)
  math(EXPR timeout "${_legtrack_timeout_${label}} * ${LEGTRACK_TEST_TIMEOUT_SCALE}")
  gtest_discover_tests(${name}
    WORKING_DIRECTORY "${CMAKE_BINARY_DIR}"
    TEST_FILTER "${filter}"
    # One variable in ENVIRONMENT only: gtest_discover_tests splits a ';' list. The data folder needs
    # none: core/data_dir.cc has LEGTRACK_DATA_DIR compiled in (LEGTRACK_DATA, if set, still wins).
    PROPERTIES ENVIRONMENT "LEGTRACK_BIN=${CMAKE_BINARY_DIR}/bin"
               ENVIRONMENT_MODIFICATION "LEGTRACK_TEST_LABEL=set:${label}"
               LABELS ${label} TIMEOUT ${timeout}
    DISCOVERY_TIMEOUT 60)
endfunction()

# A check written in Python (stdlib only) as one ctest case, labelled `unit`, with the unit timeout:
#   legtrack_add_script_test(<Suite.Case> <script> [args...])
function(legtrack_add_script_test name script)
  math(EXPR timeout "${_legtrack_timeout_unit} * ${LEGTRACK_TEST_TIMEOUT_SCALE}")
  add_test(NAME ${name} COMMAND "${Python3_EXECUTABLE}" "${script}" ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT ${timeout})
endfunction()

function(legtrack_add_test name)
  cmake_parse_arguments(ARG "" "LABEL;E2E;REAL_DATA" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main GTest::gmock)
  _legtrack_use_pch(${name} test)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/tests")
  # Test outputs go below the build folder (tests/test_util.h TempDir): two builds (Release and
  # sanitizer, or two checkouts) can run their suites at once without sharing folders in /tmp, and a
  # failed test's files stay where the build is.
  target_compile_definitions(${name} PRIVATE LEGTRACK_TEST_TMP_DIR="${CMAKE_BINARY_DIR}/test-tmp")
  set(label unit)
  if(ARG_LABEL)
    set(label ${ARG_LABEL})
  endif()
  if(NOT ARG_E2E AND NOT ARG_REAL_DATA)
    _legtrack_discover(${name} ${label} "*")
    return()
  endif()
  set(special "")
  if(ARG_REAL_DATA)
    _legtrack_discover(${name} real_data "${ARG_REAL_DATA}")
    set(special "${ARG_REAL_DATA}")
  endif()
  if(ARG_E2E)
    if(ARG_REAL_DATA)
      _legtrack_discover(${name} e2e "${ARG_E2E}-${ARG_REAL_DATA}")
      set(special "${ARG_E2E}:${ARG_REAL_DATA}")
    else()
      _legtrack_discover(${name} e2e "${ARG_E2E}")
      set(special "${ARG_E2E}")
    endif()
  endif()
  _legtrack_discover(${name} ${label} "*-${special}")
endfunction()
