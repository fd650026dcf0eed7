# The tracker's library. Segmentation: core and OpenCV (imgproc: filters and distance transforms,
# private); the tracker's other parts add render, model, prior and session (docs/ARCHITECTURE.md).
legtrack_add_library(track
  SOURCES
    local_statistics.cc
    segmentation.cc
  PUBLIC_DEPS legtrack::core Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc
)
# The step's loop and the Heaviside's vectorise only without errno from sqrt and with selects instead
# of branches (no floating-point traps: their inputs are finite, or caught after the step); like
# prior/'s kernel sums, the files then skip the shared precompiled header.
set_source_files_properties(segmentation.cc local_statistics.cc PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math" SKIP_PRECOMPILE_HEADERS ON)
