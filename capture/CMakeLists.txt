# Marker recordings (TRC, C3D), image sessions (session.yaml and the frame index) and OpenSim models
# as leg models (osim_model.cc, pugixml): no OpenCV.
legtrack_add_library(capture
  SOURCES
    c3d.cc
    file_bytes.cc
    marker_recording.cc
    osim_model.cc
    recording_io.cc
    session.cc
    trc.cc
  PUBLIC_DEPS legtrack::core legtrack::model
  PRIVATE_DEPS pugixml::pugixml
)

# The pixels of image sessions (OpenCV imgcodecs/videoio, ~200 shared libraries at process start:
# only where pixels are needed).
legtrack_add_library(capture_io
  SOURCES
    session_io.cc
  PUBLIC_DEPS legtrack::capture
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
)
