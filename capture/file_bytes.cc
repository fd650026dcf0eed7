#include "capture/file_bytes.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "core/error.h"

namespace legtrack::capture_internal {

std::string ReadFileBytes(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) {
    ThrowInputError(path.string(), std::string("cannot open for reading (") + std::strerror(errno) + ")",
                    "Check the path");
  }
  std::string bytes;
  char buffer[1 << 16];
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec) bytes.reserve(static_cast<size_t>(size));
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), file.get())) > 0) bytes.append(buffer, n);
  if (std::ferror(file.get())) {
    ThrowInputError(path.string(), std::string("read error (") + std::strerror(errno) + ")", "Check the file");
  }
  return bytes;
}

}  // namespace legtrack::capture_internal
