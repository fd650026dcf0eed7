# Marker recordings (TRC, C3D) and image sessions (session.yaml and the frame index): no OpenCV.
legtrack_add_library(capture
  SOURCES
    c3d.cc
    file_bytes.cc
    marker_recording.cc
    recording_io.cc
    session.cc
    trc.cc
  PUBLIC_DEPS legtrack::core
)

# The pixels of image sessions (OpenCV imgcodecs/videoio, ~200 shared libraries at process start:
# only where pixels are needed).
legtrack_add_library(capture_io
  SOURCES
    session_io.cc
  PUBLIC_DEPS legtrack::capture
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
)
