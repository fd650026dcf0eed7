// Content hashes (SHA-256 through OpenSSL) for provenance: which recordings a prior came from, and
// whether a pipeline stage's inputs changed.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace legtrack {

// Lower-case hex SHA-256 of a file's bytes; InputError naming the path if it cannot be read.
std::string Sha256OfFile(const std::filesystem::path& path);
std::string Sha256OfBytes(std::string_view bytes);

}  // namespace legtrack
