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
endfunction()

function(legtrack_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()

# LABEL (optional): a ctest label for every test case of the executable, e.g. `heavy` (tests that
# take minutes under the sanitizers; `make test-asan` leaves them out, `make test` runs them).
function(legtrack_add_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main GTest::gmock)
  _legtrack_use_pch(${name} test)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/tests")
  # Test outputs go below the build folder (tests/test_util.h TempDir): two builds (Release and
  # sanitizer, or two checkouts) can run their suites at once without sharing folders in /tmp, and a
  # failed test's files stay where the build is.
  target_compile_definitions(${name} PRIVATE LEGTRACK_TEST_TMP_DIR="${CMAKE_BINARY_DIR}/test-tmp")
  set(label_property "")
  if(ARG_LABEL)
    set(label_property LABELS ${ARG_LABEL})
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY "${CMAKE_BINARY_DIR}"
    # One variable only: gtest_discover_tests splits a ';' list of variables. The data folder needs
    # none: core/data_dir.cc has LEGTRACK_DATA_DIR compiled in (LEGTRACK_DATA, if set, still wins).
    PROPERTIES ENVIRONMENT "LEGTRACK_BIN=${CMAKE_BINARY_DIR}/bin" ${label_property}
    DISCOVERY_TIMEOUT 60)
endfunction()
