legtrack_add_library(capture
  SOURCES
    c3d.cc
    file_bytes.cc
    marker_recording.cc
    recording_io.cc
    trc.cc
  PUBLIC_DEPS legtrack::core
)
