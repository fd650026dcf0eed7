#include "capture/recording_io.h"

#include <string>
#include <system_error>

#include "core/error.h"
#include "core/text.h"

namespace legtrack {

MarkerRecording ReadMarkerRecording(const std::filesystem::path& path, const RecordingReadOptions& options) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    ThrowInputError(path.string(), "is a folder, not a marker recording",
                    "Name the trial files themselves (e.g. " + (path / "*.trc").string() + " or " +
                        (path / "*.c3d").string() + ")");
  }
  const std::string extension = Lower(path.extension().string());
  if (extension == ".trc") return ReadTrc(path, options.trc);
  if (extension == ".c3d") return ReadC3d(path, options.c3d);
  // The other files of a gait lab's folder, each with where it belongs instead.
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

}  // namespace legtrack
