# The index test links no OpenCV; the pixel test (images, video) is a separate executable.
legtrack_add_test(session_test
  SOURCES
    session_test.cc
  DEPS legtrack::session
)
legtrack_add_test(session_io_test
  SOURCES
    session_io_test.cc
  DEPS legtrack::session_io opencv_core opencv_videoio
)
