// Progress of long work: frames done, rate and time left, redrawn in place on a terminal (stderr),
// quiet in logs. Small by design: no Debian package offers a C++ terminal progress bar.
//
// A program run by another (legtrack-run) reports to it through a file: when the environment variable
// LEGTRACK_PROGRESS_FILE names one, the status line is also written there (replaced whole, through a
// temporary file renamed over it, at most every `file_interval` seconds and once at the end), whether
// or not a bar is drawn. The runner shows it in its own status line.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace legtrack {

struct ProgressOptions {
  // Draw the bar: kAuto draws when stderr is a terminal and the CI variable is unset.
  enum class Mode { kAuto, kAlways, kNever };
  Mode mode = Mode::kAuto;
  // Minimum time between redraws, seconds.
  double redraw_interval = 0.1;
  // Minimum time between writes of LEGTRACK_PROGRESS_FILE, seconds.
  double file_interval = 0.5;
};

// The environment variable naming the progress file (see above).
inline constexpr const char* kProgressFileVariable = "LEGTRACK_PROGRESS_FILE";

// Thread-safe: Advance() may be called from worker threads.
class Progress {
 public:
  Progress(std::string label, int64_t total, ProgressOptions options = {});
  ~Progress();  // finishes the line if Finish() was not called
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Advance(int64_t count = 1);
  // Draws the final state and ends the line (terminal only).
  void Finish();

  int64_t done() const { return done_.load(); }
  bool drawing() const { return drawing_; }
  // "label 37/120 (31%) 54.2/s, 1.5 s left" for the current state.
  std::string StatusLine() const;

 private:
  void Draw(bool final);
  void WriteFile();

  std::string label_;
  int64_t total_;
  ProgressOptions options_;
  bool drawing_;
  std::string file_;  // LEGTRACK_PROGRESS_FILE, empty: none
  bool finished_ = false;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::chrono::steady_clock::time_point last_file_;
  std::mutex mutex_;
};

}  // namespace legtrack
