// Where the shared real data (mocap/, calib/) lives: the LEGTRACK_DATA environment variable, else the
// CMake cache variable LEGTRACK_DATA_DIR (default ../shared/data beside the checkout). The data is
// read in place, never copied into the project.
#pragma once

#include <filesystem>
#include <optional>

namespace legtrack {

// The folder when it exists, else nullopt (tests then skip, naming SharedDataDirSearched()).
std::optional<std::filesystem::path> SharedDataDir();
// The folder that was looked for (for "skipped: ... not found" messages).
std::filesystem::path SharedDataDirSearched();

}  // namespace legtrack
