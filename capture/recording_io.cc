#include "capture/recording_io.h"

#include <string>
#include <system_error>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/option_fields.h"
#include "core/text.h"

namespace legtrack {
namespace {

enum class RecordingFileKind { kTrc, kC3d };

// The format of a marker file by its extension; InputError naming the file (with where the other files
// of a gait lab's folder belong) otherwise.
RecordingFileKind KindOfRecordingFile(const std::filesystem::path& path) {
  const std::string extension = Lower(path.extension().string());
  if (extension == ".trc") return RecordingFileKind::kTrc;
  if (extension == ".c3d") return RecordingFileKind::kC3d;
  std::string hint = "Marker recordings must be .trc or .c3d files";
  if (extension == ".mot" || extension == ".sto") {
    hint = "This looks like an OpenSim motion (joint angles), not markers: give it to legtrack-convert with "
           "--reference (the trial's reference angles), or to legtrack-prior build";
  } else if (extension == ".osim" || extension == ".yaml") {
    hint = "This looks like a model: give it to legtrack-convert with --model";
  } else if (extension == ".xml") {
    hint = "This looks like an OpenSim setup file: give an IK setup to legtrack-convert with --ik-setup";
  }
  ThrowInputError(path.string(), "unknown marker file extension '" + path.extension().string() + "'", hint);
}

MarkerRecording Parse(RecordingFileKind kind, std::string_view bytes, const std::filesystem::path& source,
                      const RecordingReadOptions& options) {
  MarkerRecording recording =
      kind == RecordingFileKind::kTrc ? ParseTrc(bytes, source, options.trc) : ParseC3d(bytes, source, options.c3d);
  if (recording.NumFrames() == 0) {
    // Said here, not later as markers that match no marker set.
    ThrowInputError(source.string(),
                    kind == RecordingFileKind::kTrc
                        ? "has no frames: no data row follows the header (NumFrames " +
                              recording.metadata().at("trc.NumFrames") + ")"
                        : "has no frames (its frame range is empty)",
                    "Export the trial again with its frames (a marker recording needs at least one)");
  }
  return recording;
}

}  // namespace

MarkerRecording ReadMarkerRecording(const std::filesystem::path& path, const RecordingReadOptions& options,
                                    std::string* sha256) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    ThrowInputError(path.string(), "is a folder, not a marker recording",
                    "Name the trial files themselves (e.g. " + (path / "*.trc").string() + " or " +
                        (path / "*.c3d").string() + ")");
  }
  const RecordingFileKind kind = KindOfRecordingFile(path);
  const std::string bytes = ReadFileToString(path);  // the only read of the file
  if (sha256 != nullptr) *sha256 = Sha256OfBytes(bytes);
  return Parse(kind, bytes, path, options);
}

MarkerRecording ParseMarkerRecording(std::string_view bytes, const std::filesystem::path& source,
                                     const RecordingReadOptions& options) {
  return Parse(KindOfRecordingFile(source), bytes, source, options);
}

void VisitFields(RecordingReadOptions& o, OptionVisitor& v) {
  const std::vector<std::string> axes = {"auto", "y", "z"};
  VisitChoice(v, {"trc_up_axis", "Vertical axis of TRC files: auto (Y, OpenSim's convention), y or z"}, &o.trc.up_axis,
              UpAxisToString, StringToUpAxis, axes);
  v.Field({"trc_allow_short_rows", "Read a TRC row that stops at a marker boundary with the markers left out missing"},
          &o.trc.allow_short_rows);
  v.Field({"trc_require_header_frame_count", "A TRC file's data rows must number its header's NumFrames"},
          &o.trc.require_header_frame_count);
  VisitChoice(v, {"c3d_up_axis", "Vertical axis of C3D files: auto (POINT:Y_SCREEN, else Z), y or z"}, &o.c3d.up_axis,
              UpAxisToString, StringToUpAxis, axes);
}

}  // namespace legtrack
