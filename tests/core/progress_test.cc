#include "core/progress.h"

#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace legtrack {
namespace {

TEST(Progress, CountsAdvancesFromManyThreadsAndReportsRate) {
  ProgressOptions options;
  options.mode = ProgressOptions::Mode::kNever;
  Progress progress("frames", 4000, options);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 1000; ++i) progress.Advance();
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(progress.done(), 4000);
  EXPECT_FALSE(progress.drawing());
  EXPECT_THAT(progress.StatusLine(), ::testing::StartsWith("frames 4000/4000 (100%)"));
  EXPECT_THAT(progress.StatusLine(), ::testing::HasSubstr("/s, 0.0 s left"));
}

TEST(Progress, StaysQuietWhenNotOnATerminal) {
  // ctest runs with stderr redirected: the automatic mode must not draw there.
  Progress progress("quiet", 10);
  EXPECT_FALSE(progress.drawing());
}

}  // namespace
}  // namespace legtrack
