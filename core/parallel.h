// The project's one parallel loop, on oneTBB (Debian's libtbb-dev): a persistent pool of worker
// threads (no thread started per call, which cost 20-50 us per loop before), work stealing across
// uneven items, and exceptions carried back to the caller.
//
//   ParallelFor(0, num_frames, [&](int64_t i) { Render(i); });
//   ParallelForRanges(0, height, [&](int64_t y0, int64_t y1) { for (...) ...; }, {.grain = 16});
//
// The body's result must not depend on which thread ran it or in which order (seed per item, write
// per item), so that outputs are the same for any thread count. Per-thread scratch space: size it by
// MaxWorkers() and index it by WorkerIndex() inside the body.
#pragma once

#include <cstdint>
#include <type_traits>
#include <utility>

namespace legtrack {

// A non-owning reference to a callable (what std::function_ref is in C++26): taking one never
// allocates, unlike std::function, so a loop in a hot path costs no heap traffic. Valid while the
// callable it was made from lives (a lambda passed straight to ParallelFor is).
template <typename Signature>
class FunctionRef;
template <typename R, typename... Args>
class FunctionRef<R(Args...)> {
 public:
  template <typename F, typename = std::enable_if_t<!std::is_same_v<std::decay_t<F>, FunctionRef>>>
  FunctionRef(F&& f)  // NOLINT(google-explicit-constructor): made implicitly from a lambda
      : object_(const_cast<void*>(static_cast<const void*>(&f))),
        call_([](void* object, Args... args) -> R {
          return (*static_cast<std::remove_reference_t<F>*>(object))(std::forward<Args>(args)...);
        }) {}
  R operator()(Args... args) const { return call_(object_, std::forward<Args>(args)...); }

 private:
  void* object_;
  R (*call_)(void*, Args...);
};

struct ParallelOptions {
  // Threads to use, the caller's included. 0 (default): DefaultThreadCount(). 1 runs the loop on the
  // calling thread, in order.
  int num_threads = 0;
  // Smallest number of consecutive items given to one thread at a time (default 1). Raise it when an
  // item costs less than a few microseconds.
  int64_t grain = 1;
};

// The LEGTRACK_THREADS environment variable when it holds a positive integer, else the number of
// cores. Every tool's default; a thread count the caller sets overrides it.
int DefaultThreadCount();

// Runs body(i) for every i in [begin, end). The first exception a body throws is rethrown here once
// the loop has stopped (items not yet started are skipped).
void ParallelFor(int64_t begin, int64_t end, FunctionRef<void(int64_t)> body,
                 const ParallelOptions& options = {});

// Runs body(b, e) over consecutive sub-ranges [b, e) that cover [begin, end) once, each at least
// options.grain long (but the last; the same chunks for any thread count): one call per chunk, for
// loops whose items are cheap.
void ParallelForRanges(int64_t begin, int64_t end, FunctionRef<void(int64_t, int64_t)> body,
                       const ParallelOptions& options = {});

// The number of distinct WorkerIndex() values a loop run with `options` can see.
int MaxWorkers(const ParallelOptions& options = {});
// Inside a ParallelFor body: this thread's index in [0, MaxWorkers()), fixed while the body runs.
// Outside one: 0.
int WorkerIndex();

}  // namespace legtrack
