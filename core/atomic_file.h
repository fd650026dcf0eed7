// Atomic file output: write to a temporary file in the destination's folder, then rename over the
// destination. A crash or an exception never leaves a half-written result that a rerun would trust.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace legtrack {

// Writes `contents` to `path` atomically; creates missing parent folders. Throws InputError naming
// the path when the folder cannot be written.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

// Stream-style atomic writer: write to stream(), then Commit(). Destroyed without Commit() (for
// example during stack unwinding), it removes the temporary file and leaves `path` untouched.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::filesystem::path path, bool binary = false);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  std::ostream& stream() { return stream_; }
  // The temporary path being written (for libraries that want a file name, e.g. PCL or OpenCV):
  // write there, close it yourself, then call Commit().
  const std::filesystem::path& temporary_path() const { return temporary_path_; }
  // Flushes, closes and renames the temporary file over the destination.
  void Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temporary_path_;
  std::ofstream stream_;
  bool committed_ = false;
};

// Reads a whole file; throws InputError naming the path when it cannot be read.
std::string ReadFileToString(const std::filesystem::path& path);

}  // namespace legtrack
