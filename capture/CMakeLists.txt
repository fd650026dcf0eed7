# Image sessions: session.yaml and the frame index (no OpenCV), and, separately, the pixels (OpenCV
# imgcodecs/videoio, ~200 shared libraries at process start: only where pixels are needed).
legtrack_add_library(session
  SOURCES
    session.cc
  PUBLIC_DEPS legtrack::core
)
legtrack_add_library(session_io
  SOURCES
    session_io.cc
  PUBLIC_DEPS legtrack::session
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
)
