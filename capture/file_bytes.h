// Internal to capture/: whole-file reads in one system call (core's ReadFileToString goes through a
// stringstream, which costs ~10 ms per MB here and dominated reading a C3D).
#pragma once

#include <filesystem>
#include <string>

namespace legtrack::capture_internal {

// The bytes of the file; InputError naming the path when it cannot be opened or read.
std::string ReadFileBytes(const std::filesystem::path& path);

}  // namespace legtrack::capture_internal
