#include "core/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>

#include "core/error.h"
#include "core/output_transaction.h"

namespace legtrack {
namespace {

std::filesystem::path TemporaryPathFor(const std::filesystem::path& path) {
  static std::atomic<int> counter{0};
  std::ostringstream name;
  name << "." << path.filename().string() << ".tmp." << ::getpid() << "." << counter++;
  return path.parent_path() / name.str();
}

// Removes the temporaries of `path` that a killed run left (".<name>.tmp.<pid>.<n>" of a process that
// no longer runs): a rerun at the same place keeps nothing of the run that was killed. Another live
// process's temporary is left alone.
void RemoveStaleTemporaries(const std::filesystem::path& path) {
  const std::filesystem::path parent = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  const std::string prefix = "." + path.filename().string() + ".tmp.";
  std::error_code ec;
  for (std::filesystem::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string rest = name.substr(prefix.size());  // "<pid>.<n>"
    const size_t dot = rest.find('.');
    if (dot == std::string::npos || dot == 0) continue;
    char* end_pid = nullptr;
    const long pid = std::strtol(rest.c_str(), &end_pid, 10);
    if (end_pid != rest.c_str() + dot || pid <= 0) continue;
    if (pid == ::getpid() || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code ignored;
    std::filesystem::remove(it->path(), ignored);
  }
}

void EnsureParent(const std::filesystem::path& path) {
  const auto parent = path.parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(parent, ec);
  if (ec) {
    ThrowInputError(parent.string(), "cannot create the output folder (" + ec.message() + ")",
                    "Choose an output path in a folder you can write to");
  }
}

}  // namespace

void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents) {
  AtomicFileWriter writer(path, /*binary=*/true);
  writer.stream().write(contents.data(), static_cast<std::streamsize>(contents.size()));
  writer.Commit();
}

AtomicFileWriter::AtomicFileWriter(std::filesystem::path path, bool binary)
    : path_(std::move(path)) {
  std::error_code ec;
  if (std::filesystem::is_directory(path_, ec)) {
    ThrowInputError(path_.string(), "is a folder, where a file is to be written",
                    "Give a file path (nothing was written), or move the folder away");
  }
  EnsureParent(path_);
  RemoveStaleTemporaries(path_);
  temporary_path_ = TemporaryPathFor(path_);
  stream_.open(temporary_path_, binary ? std::ios::out | std::ios::binary : std::ios::out);
  if (!stream_) {
    ThrowInputError(path_.string(), std::string("cannot open for writing (") + std::strerror(errno) + ")",
                    "Check that the folder exists and is writable");
  }
}

AtomicFileWriter::~AtomicFileWriter() {
  if (!committed_) {
    if (stream_.is_open()) stream_.close();
    std::error_code ec;
    std::filesystem::remove(temporary_path_, ec);
  }
}

void AtomicFileWriter::Commit() {
  LEGTRACK_CHECK(!committed_) << "Commit() called twice for " << path_;
  if (stream_.is_open()) {
    stream_.flush();
    bool ok = static_cast<bool>(stream_);
    stream_.close();
    ok = ok && static_cast<bool>(stream_);
    if (!ok) {
      // The stream keeps no error code; errno holds the failed write's unless something since set it,
      // so only the causes a write can have are named.
      const int error = errno;
      const bool write_error = error == ENOSPC || error == EDQUOT || error == EIO || error == EFBIG || error == EROFS;
      std::error_code ec;
      std::filesystem::remove(temporary_path_, ec);
      committed_ = true;
      ThrowInputError(path_.string(),
                      std::string("writing failed (") + (write_error ? std::strerror(error) : "disk full?") + ")",
                      "Free space and run again");
    }
  } else {
    // Written by a library to temporary_path(): it must be there, whole (the writer checked its status).
    std::error_code ec;
    if (!std::filesystem::is_regular_file(temporary_path_, ec)) {
      committed_ = true;
      ThrowInputError(path_.string(), "the file was not written", "Free space and run again");
    }
  }
  if (OutputTransaction* transaction = OutputTransaction::Current()) {
    transaction->Defer(temporary_path_, path_);
    committed_ = true;
    return;
  }
  std::error_code ec;
  std::filesystem::rename(temporary_path_, path_, ec);
  committed_ = true;
  if (ec) {
    const std::string reason = ec.message();
    std::filesystem::remove(temporary_path_, ec);
    ThrowInputError(path_.string(), "cannot replace the file (" + reason + ")",
                    "Check the folder's permissions and free space");
  }
}

std::string ReadFileToString(const std::filesystem::path& path) {
  // stdio in 64 KiB chunks into a reserved string: an ifstream through a stringstream cost ~10 ms
  // per MB here, which dominated reading a C3D recording.
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) {
    ThrowInputError(path.string(), std::string("cannot open for reading (") + std::strerror(errno) + ")",
                    "Check the path");
  }
  std::string bytes;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec) bytes.reserve(static_cast<size_t>(size));
  char buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), file.get())) > 0) bytes.append(buffer, n);
  if (std::ferror(file.get())) {
    ThrowInputError(path.string(), std::string("read error (") + std::strerror(errno) + ")", "Check the file");
  }
  return bytes;
}

}  // namespace legtrack
