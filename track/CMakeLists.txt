# The tracker's library. Segmentation: core and OpenCV (imgproc: filters and distance transforms,
# private); the tracker's other parts add render, model, prior and session (docs/ARCHITECTURE.md).
legtrack_add_library(track
  SOURCES
    local_statistics.cc
    segmentation.cc
  PUBLIC_DEPS legtrack::core Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc
)
