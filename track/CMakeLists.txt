# The tracker (sections 2 and 3 of the paper): docs/ARCHITECTURE.md, track/tracker.h.
#   track        segmentation (OpenCV imgproc: filters, distance transforms; private), the projected
#                model (render), the pose solver with the prior rows
legtrack_add_library(track
  SOURCES
    local_statistics.cc
    model_view.cc
    pose_solver.cc
    segmentation.cc
  PUBLIC_DEPS legtrack::core legtrack::model legtrack::prior Eigen3::Eigen
  PRIVATE_DEPS legtrack::render opencv_core opencv_imgproc
)
