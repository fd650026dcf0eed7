#include "capture/recording_io.h"

#include <cctype>
#include <string>

#include "core/error.h"

namespace legtrack {

MarkerRecording ReadMarkerRecording(const std::filesystem::path& path, const RecordingReadOptions& options) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".trc") return ReadTrc(path, options.trc);
  if (extension == ".c3d") return ReadC3d(path, options.c3d);
  ThrowInputError(path.string(), "unknown marker file extension '" + path.extension().string() + "'",
                  "Marker recordings must be .trc or .c3d files");
}

}  // namespace legtrack
