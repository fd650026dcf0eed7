# Every third-party lookup of the project, in one place. Targets used downstream:
#   Eigen3::Eigen  pugixml::pugixml  tomlplusplus::tomlplusplus  ZLIB::ZLIB  TBB::tbb  Ceres::ceres  flann::flann_cpp  CLI11::CLI11  yaml-cpp  apriltag::apriltag apriltag::apriltag-utils
#   opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs opencv_videoio opencv_aruco opencv_objdetect ...  GTest::gtest_main  benchmark::benchmark
#   legtrack_pcl (an interface target with PCL's include dirs, definitions and libraries; legtrack_pcl_scan adds
#   the k-d tree, features and segmentation)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d imgcodecs videoio aruco objdetect)
find_package(flann CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)  # command lines of the legtrack-* tools
find_package(Threads REQUIRED)
find_package(apriltag CONFIG REQUIRED)
find_package(pugixml CONFIG REQUIRED)  # OpenSim .osim models (capture/osim_model.cc), Qualisys rigs (calib/rig_import.cc)
find_package(tomlplusplus CONFIG REQUIRED)  # Anipose / Pose2Sim rigs (calib/rig_import.cc); Debian builds it as a shared library
find_package(ZLIB REQUIRED)  # the PNG pHYs chunk's CRC-32 (core/image_file.cc)
find_package(TBB CONFIG REQUIRED)  # the one parallel loop (core/parallel.cc)

find_package(Ceres 2.1 REQUIRED)
# Debian's Ceres 2.1 config points the imported target at the static libceres.a (3.3 MB in every
# executable); use the shared library beside it.
get_target_property(_ceres_loc Ceres::ceres IMPORTED_LOCATION_RELEASE)
if(_ceres_loc MATCHES "\\.a$")
  string(REGEX REPLACE "\\.a$" ".so" _ceres_so "${_ceres_loc}")
  if(EXISTS "${_ceres_so}")
    set_target_properties(Ceres::ceres PROPERTIES IMPORTED_LOCATION_RELEASE "${_ceres_so}")
  endif()
endif()

# PCL without VTK: saves configure time and 45 libraries per link line.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.12 REQUIRED COMPONENTS common io)
add_library(legtrack_pcl INTERFACE)
target_include_directories(legtrack_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_compile_definitions(legtrack_pcl INTERFACE ${PCL_DEFINITIONS})
target_link_libraries(legtrack_pcl INTERFACE ${PCL_LIBRARIES})
# The scan fit (model/scan_fit*.cc) also uses PCL's k-d tree, normals and plane segmentation.
find_package(PCL 1.12 REQUIRED COMPONENTS common io kdtree search features sample_consensus segmentation)
add_library(legtrack_pcl_scan INTERFACE)
target_link_libraries(legtrack_pcl_scan INTERFACE legtrack_pcl ${PCL_LIBRARIES})

if(LEGTRACK_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)  # scripts/check_architecture.py
endif()
if(LEGTRACK_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
