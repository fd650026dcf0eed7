#include "core/data_dir.h"

#include <cstdlib>

#ifndef LEGTRACK_DEFAULT_DATA_DIR
#define LEGTRACK_DEFAULT_DATA_DIR "../shared/data"
#endif

namespace legtrack {

std::filesystem::path SharedDataDirSearched() {
  if (const char* env = std::getenv("LEGTRACK_DATA"); env != nullptr && *env != '\0') return env;
  return LEGTRACK_DEFAULT_DATA_DIR;
}

std::optional<std::filesystem::path> SharedDataDir() {
  const auto dir = SharedDataDirSearched();
  std::error_code ec;
  if (std::filesystem::is_directory(dir, ec)) return dir;
  return std::nullopt;
}

}  // namespace legtrack
