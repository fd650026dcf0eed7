#include "core/parallel.h"

#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

namespace legtrack {
namespace {

TEST(ParallelFor, VisitsEveryIndexOnceForAnyThreadCount) {
  for (int threads : {0, 1, 2, 3, 8}) {
    std::vector<std::atomic<int>> visits(1000);
    ParallelFor(0, 1000, [&](int64_t i) { ++visits[i]; }, {.num_threads = threads});
    for (size_t i = 0; i < visits.size(); ++i) ASSERT_EQ(visits[i].load(), 1) << "index " << i << ", threads " << threads;
  }
  int calls = 0;
  ParallelFor(5, 5, [&](int64_t) { ++calls; });
  ParallelFor(7, 3, [&](int64_t) { ++calls; });
  EXPECT_EQ(calls, 0) << "an empty range runs nothing";
}

TEST(ParallelFor, OneThreadRunsInOrderOnTheCaller) {
  std::vector<int64_t> order;
  const auto caller = std::this_thread::get_id();
  bool elsewhere = false;
  ParallelFor(
      0, 50,
      [&](int64_t i) {
        order.push_back(i);
        elsewhere |= std::this_thread::get_id() != caller;
      },
      {.num_threads = 1});
  ASSERT_EQ(order.size(), 50u);
  for (int64_t i = 0; i < 50; ++i) EXPECT_EQ(order[i], i);
  EXPECT_FALSE(elsewhere);
}

TEST(ParallelFor, AWorkersExceptionReachesTheCallerWithItsType) {
  std::atomic<int> started{0};
  EXPECT_THROW(ParallelFor(
                   0, 10000,
                   [&](int64_t i) {
                     ++started;
                     if (i == 137) ThrowInputError("frame 137", "bad frame");
                   },
                   {.num_threads = 2}),
               InputError);
  EXPECT_LT(started.load(), 10000) << "the loop stops after the exception";
  try {
    ParallelFor(0, 100, [](int64_t i) { if (i == 99) throw std::runtime_error("ninety-nine"); }, {.num_threads = 2});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "ninety-nine");
  }
}

TEST(ParallelFor, RangesCoverTheRangeOnceInChunksOfAtLeastTheGrain) {
  std::vector<std::atomic<int>> visits(1003);
  std::atomic<int> short_chunks{0};
  ParallelForRanges(
      0, 1003,
      [&](int64_t b, int64_t e) {
        if (e - b < 10 && e != 1003) ++short_chunks;
        for (int64_t i = b; i < e; ++i) ++visits[i];
      },
      {.num_threads = 2, .grain = 10});
  for (size_t i = 0; i < visits.size(); ++i) ASSERT_EQ(visits[i].load(), 1) << i;
  EXPECT_EQ(short_chunks.load(), 0);
}

TEST(ParallelFor, WorkerIndexIsBelowMaxWorkersAndFixedWithinABody) {
  const ParallelOptions options{.num_threads = 2};
  const int workers = MaxWorkers(options);
  EXPECT_EQ(workers, 2);
  std::atomic<int> bad{0};
  ParallelFor(
      0, 2000,
      [&](int64_t) {
        const int index = WorkerIndex();
        if (index < 0 || index >= workers) ++bad;
        volatile double x = 0;
        for (int k = 0; k < 100; ++k) x = x + k;
        if (WorkerIndex() != index) ++bad;
      },
      options);
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(WorkerIndex(), 0) << "outside a loop";
}

// Per-worker scratch indexed by WorkerIndex() stays private to one body at a time even when the
// body runs a nested loop (the simulator renders views in parallel, each with parallel rows).
TEST(ParallelFor, NestedLoopsNeverShareAWorkersScratchBetweenTwoBodies) {
  const ParallelOptions outer{.num_threads = 2};
  std::vector<std::atomic<int>> busy(MaxWorkers(outer));
  std::atomic<int> overlaps{0};
  std::atomic<int64_t> inner_items{0};
  ParallelFor(
      0, 64,
      [&](int64_t) {
        const int w = WorkerIndex();
        if (busy[w].fetch_add(1) != 0) ++overlaps;
        ParallelFor(0, 100, [&](int64_t) { ++inner_items; }, {.num_threads = 2});
        busy[w].fetch_sub(1);
      },
      outer);
  EXPECT_EQ(overlaps.load(), 0);
  EXPECT_EQ(inner_items.load(), 6400);
}

// A serial loop inside a parallel one counts its own workers: its scratch has one entry.
TEST(ParallelFor, ASerialLoopNestedInAParallelOneSeesWorkerZero) {
  std::atomic<int> bad{0};
  ParallelFor(
      0, 200,
      [&](int64_t) {
        const int outer = WorkerIndex();
        ParallelFor(0, 3, [&](int64_t) { bad += WorkerIndex() != 0; }, {.num_threads = 1});
        bad += WorkerIndex() != outer;
      },
      {.num_threads = 2});
  EXPECT_EQ(bad.load(), 0);
}

TEST(ParallelFor, TheEnvironmentSetsTheDefaultThreadCount) {
  const char* old = std::getenv("LEGTRACK_THREADS");
  const std::string saved = old ? old : "";
  setenv("LEGTRACK_THREADS", "3", 1);
  EXPECT_EQ(DefaultThreadCount(), 3);
  EXPECT_EQ(MaxWorkers(), 3);
  setenv("LEGTRACK_THREADS", "lots", 1);
  EXPECT_GE(DefaultThreadCount(), 1) << "an unreadable value falls back to the cores";
  if (old) setenv("LEGTRACK_THREADS", saved.c_str(), 1); else unsetenv("LEGTRACK_THREADS");
}

}  // namespace
}  // namespace legtrack
