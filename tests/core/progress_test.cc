#include "core/progress.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/test_util.h"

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

std::string FirstLine(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

// A program run by legtrack-run reports through LEGTRACK_PROGRESS_FILE even with no terminal: its
// status line at the start, while it works (at most every file_interval) and at the end, the file
// replaced whole each time (no temporary left).
TEST(Progress, WritesItsStatusToTheProgressFileWithoutATerminal) {
  const std::filesystem::path file = test::OutputPath("progress.txt");
  ::setenv(kProgressFileVariable, file.c_str(), 1);
  {
    ProgressOptions options;
    options.file_interval = 0.0;  // every advance
    Progress progress("frames", 10, options);
    EXPECT_FALSE(progress.drawing());
    EXPECT_THAT(FirstLine(file), ::testing::StartsWith("frames 0/10 (0%)"));
    for (int i = 0; i < 4; ++i) progress.Advance();
    EXPECT_THAT(FirstLine(file), ::testing::StartsWith("frames 4/10 (40%)"));
    for (int i = 0; i < 6; ++i) progress.Advance();
    progress.Finish();
    EXPECT_THAT(FirstLine(file), ::testing::StartsWith("frames 10/10 (100%)"));
  }
  ::unsetenv(kProgressFileVariable);
  EXPECT_FALSE(std::filesystem::exists(file.string() + ".tmp"));
  std::filesystem::remove(file);
  { Progress unreported("frames", 10); }
  EXPECT_FALSE(std::filesystem::exists(file)) << "written without the variable";
}

}  // namespace
}  // namespace legtrack
