// Reads a marker recording of either format, chosen by the file extension (.trc or .c3d, any case).
#pragma once

#include <filesystem>

#include "capture/c3d.h"
#include "capture/marker_recording.h"
#include "capture/trc.h"

namespace legtrack {

struct RecordingReadOptions {
  TrcReadOptions trc;
  C3dReadOptions c3d;
};

// ReadTrc or ReadC3d by extension; any other extension is an InputError naming the file.
MarkerRecording ReadMarkerRecording(const std::filesystem::path& path, const RecordingReadOptions& options = {});

}  // namespace legtrack
