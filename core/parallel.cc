#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace legtrack {
namespace {

int ThreadsFor(const ParallelOptions& options) {
  return options.num_threads > 0 ? options.num_threads : DefaultThreadCount();
}

// One arena per thread count, made once: an arena keeps its threads between loops.
tbb::task_arena& ArenaFor(int threads) {
  static std::mutex mutex;
  static std::vector<std::unique_ptr<tbb::task_arena>> arenas(257);
  threads = std::clamp(threads, 1, 256);
  std::lock_guard<std::mutex> lock(mutex);
  std::unique_ptr<tbb::task_arena>& arena = arenas[threads];
  if (!arena) arena = std::make_unique<tbb::task_arena>(threads);
  return *arena;
}

// The innermost loop's worker index of this thread (WorkerIndex()), set around every body call, so
// that a serial loop nested in a parallel one counts its own workers (0), not the outer loop's.
thread_local int t_worker_index = 0;

class ScopedWorkerIndex {
 public:
  explicit ScopedWorkerIndex(int index) : saved_(t_worker_index) { t_worker_index = index; }
  ~ScopedWorkerIndex() { t_worker_index = saved_; }
  ScopedWorkerIndex(const ScopedWorkerIndex&) = delete;
  ScopedWorkerIndex& operator=(const ScopedWorkerIndex&) = delete;

 private:
  int saved_;
};

}  // namespace

int DefaultThreadCount() {
  if (const char* env = std::getenv("LEGTRACK_THREADS")) {
    char* end = nullptr;
    const long n = std::strtol(env, &end, 10);
    if (end != env && *end == '\0' && n > 0) return static_cast<int>(std::min(n, 256L));
  }
  return std::max(1, tbb::info::default_concurrency());
}

void ParallelForRanges(int64_t begin, int64_t end, FunctionRef<void(int64_t, int64_t)> body,
                       const ParallelOptions& options) {
  if (end <= begin) return;
  const int threads = ThreadsFor(options);
  const int64_t grain = std::max<int64_t>(1, options.grain);
  if (threads == 1 || end - begin <= grain) {
    const ScopedWorkerIndex index(0);
    body(begin, end);
    return;
  }
  // Chunks of exactly `grain` items (the last one shorter), the same for any thread count; TBB's
  // own splitting would make them as short as grain / 2. tbb::parallel_for cancels the remaining
  // chunks on an exception and rethrows it here.
  const int64_t chunks = (end - begin + grain - 1) / grain;
  ArenaFor(threads).execute([&] {
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, chunks, 1), [&](const tbb::blocked_range<int64_t>& r) {
      // Isolated: a thread waiting inside a nested loop of this chunk's body must not pick up another
      // chunk of this loop, which would run two bodies at once with one WorkerIndex() (and so one
      // scratch space) on the same thread.
      tbb::this_task_arena::isolate([&] {
        const ScopedWorkerIndex index(std::max(0, tbb::this_task_arena::current_thread_index()));
        for (int64_t c = r.begin(); c < r.end(); ++c) body(begin + c * grain, std::min(end, begin + (c + 1) * grain));
      });
    });
  });
}

void ParallelFor(int64_t begin, int64_t end, FunctionRef<void(int64_t)> body,
                 const ParallelOptions& options) {
  ParallelForRanges(
      begin, end,
      [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) body(i);
      },
      options);
}

int MaxWorkers(const ParallelOptions& options) { return std::clamp(ThreadsFor(options), 1, 256); }

int WorkerIndex() { return t_worker_index; }

}  // namespace legtrack
