# The tracker (sections 2 and 3 of the paper): docs/ARCHITECTURE.md, track/tracker.h.
#   track        segmentation (OpenCV imgproc: filters, distance transforms; private), the projected
#                model (render), correspondences, the pose solver with the prior rows, the frame loop
legtrack_add_library(track
  SOURCES
    contour_matching.cc
    local_statistics.cc
    model_view.cc
    pose_solver.cc
    segmentation.cc
    tracker.cc
  PUBLIC_DEPS legtrack::core legtrack::model legtrack::prior Eigen3::Eigen
  PRIVATE_DEPS legtrack::render opencv_core opencv_imgproc
)

# The track stage's library side: inputs read and checked, the frame loop over a session, outputs,
# overlays (OpenCV imgproc drawing and videoio's writer) and resume.
legtrack_add_library(track_tool
  SOURCES
    overlay.cc
    track_inputs.cc
    track_stage.cc
  PUBLIC_DEPS legtrack::track legtrack::session
  PRIVATE_DEPS legtrack::capture_io legtrack::core_io opencv_core opencv_imgproc opencv_videoio
)

legtrack_add_executable(legtrack-track
  SOURCES legtrack_track_main.cc
  DEPS legtrack::track_tool CLI11::CLI11
)
