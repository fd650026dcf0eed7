// Reads a marker recording of either format, chosen by the file extension (.trc or .c3d, any case).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "capture/c3d.h"
#include "capture/marker_recording.h"
#include "capture/trc.h"

namespace legtrack {

struct RecordingReadOptions {
  TrcReadOptions trc;
  C3dReadOptions c3d;
};

// RecordingReadOptions as declared fields (core/option_fields.h): trc_up_axis, trc_allow_short_rows,
// trc_require_header_frame_count, c3d_up_axis (keep_non_marker_points is a library caller's choice).
class OptionVisitor;
void VisitFields(RecordingReadOptions& options, OptionVisitor& visit);

// ReadTrc or ReadC3d by extension; any other extension (or a folder) is an InputError naming the file,
// before anything is read. The file is read once; `sha256`, when given, receives the SHA-256 of the bytes
// parsed (core/hash.h), so a run record's hash describes what was read even if the file changes after.
// A file without frames (a TRC without data rows, a C3D with an empty frame range) is an InputError
// saying so.
MarkerRecording ReadMarkerRecording(const std::filesystem::path& path, const RecordingReadOptions& options = {},
                                    std::string* sha256 = nullptr);

// The same from a file's bytes already read: ParseTrc or ParseC3d by the extension of `source`, which
// names the data in messages and becomes recording.source(). An unknown extension is an InputError.
MarkerRecording ParseMarkerRecording(std::string_view bytes, const std::filesystem::path& source,
                                     const RecordingReadOptions& options = {});

}  // namespace legtrack
