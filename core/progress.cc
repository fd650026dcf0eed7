#include "core/progress.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <system_error>

namespace legtrack {

Progress::Progress(std::string label, int64_t total, ProgressOptions options)
    : label_(std::move(label)), total_(total), options_(options) {
  switch (options_.mode) {
    case ProgressOptions::Mode::kAlways: drawing_ = true; break;
    case ProgressOptions::Mode::kNever: drawing_ = false; break;
    case ProgressOptions::Mode::kAuto: drawing_ = ::isatty(2) && std::getenv("CI") == nullptr; break;
  }
  if (const char* file = std::getenv(kProgressFileVariable); file != nullptr) file_ = file;
  start_ = last_draw_ = last_file_ = std::chrono::steady_clock::now();
  if (!file_.empty()) WriteFile();
}

Progress::~Progress() {
  if (!finished_) Finish();
}

void Progress::Advance(int64_t count) {
  done_ += count;
  if (!drawing_ && file_.empty()) return;
  const auto now = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  if (!file_.empty() && std::chrono::duration<double>(now - last_file_).count() >= options_.file_interval) {
    last_file_ = now;
    WriteFile();
  }
  if (!drawing_ || std::chrono::duration<double>(now - last_draw_).count() < options_.redraw_interval) return;
  last_draw_ = now;
  Draw(false);
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!file_.empty()) WriteFile();
  if (drawing_) Draw(true);
}

// Best effort, never an error: the file only feeds a status line. Written whole to a temporary file
// and renamed over the last one, so a reader never sees half a line.
void Progress::WriteFile() {
  const std::string temporary = file_ + ".tmp";
  {
    std::ofstream out(temporary, std::ios::trunc);
    if (!out) return;
    out << StatusLine() << "\n";
    if (!out) return;
  }
  std::error_code ec;
  std::filesystem::rename(temporary, file_, ec);
}

std::string Progress::StatusLine() const {
  const int64_t done = done_.load();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  char buffer[256];
  if (total_ > 0) {
    const double left = rate > 0 ? (total_ - done) / rate : 0.0;
    std::snprintf(buffer, sizeof(buffer), "%s %lld/%lld (%d%%) %.1f/s, %.1f s left", label_.c_str(),
                  static_cast<long long>(done), static_cast<long long>(total_),
                  static_cast<int>(100.0 * done / total_), rate, left);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%s %lld %.1f/s", label_.c_str(), static_cast<long long>(done), rate);
  }
  return buffer;
}

void Progress::Draw(bool final) {
  std::fprintf(stderr, "\r\033[K%s%s", StatusLine().c_str(), final ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace legtrack
