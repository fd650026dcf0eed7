cmake_minimum_required(VERSION 3.25)
project(legtrack VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  # Release with tests is faster to build and run than Debug on a 2-core machine.
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LEGTRACK_BUILD_TESTS "Build the unit, contract and end-to-end tests" ON)
option(LEGTRACK_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
option(LEGTRACK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LEGTRACK_WERROR "Treat compiler warnings as errors" OFF)
set(LEGTRACK_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared real data (mocap/, calib/); the LEGTRACK_DATA environment variable overrides it at run time")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_SOURCE_DIR}/cmake")
include(Toolchain)
include(Dependencies)
include(LegtrackHelpers)

if(LEGTRACK_BUILD_TESTS)
  enable_testing()
endif()

# Libraries, lowest layer first (docs/ARCHITECTURE.md).
add_subdirectory(core)
add_subdirectory(render)
add_subdirectory(calib)
add_subdirectory(model)
add_subdirectory(prior)
add_subdirectory(capture)
add_subdirectory(sim)
add_subdirectory(track)
add_subdirectory(pipelines)

if(LEGTRACK_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(LEGTRACK_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# The libraries and executables with their links, for the architecture check (tests/CMakeLists.txt).
legtrack_write_target_list()
