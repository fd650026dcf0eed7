#include "core/text.h"

#include <cstddef>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace legtrack {
namespace {

using ::testing::ElementsAre;

TEST(Text, TrimAndLower) {
  EXPECT_EQ(Trim(" \t a b \r\n"), "a b");
  EXPECT_EQ(Trim(" \t\r\n"), "");
  EXPECT_EQ(TrimView("x"), "x");
  EXPECT_EQ(Lower("Hip_Flexion_R.MOT"), "hip_flexion_r.mot");
}

TEST(Text, SplitTrimmedKeepsEmptyFieldsLikeACsvRow) {
  EXPECT_THAT(SplitTrimmed(" a , b,,c ", ','), ElementsAre("a", "b", "", "c"));
  EXPECT_THAT(SplitTrimmed("a,b,", ','), ElementsAre("a", "b", ""));
  EXPECT_THAT(SplitTrimmed(",", ','), ElementsAre("", ""));
  EXPECT_TRUE(SplitTrimmed("", ',').empty());
}

TEST(Text, SplitTabsOrWhitespaceFollowsTheStorageLayout) {
  // Tabs present: labels may hold spaces, empty fields are dropped.
  EXPECT_THAT(SplitTabsOrWhitespace("time\thip flexion r\t\tknee "), ElementsAre("time", "hip flexion r", "knee"));
  // No tabs: runs of whitespace separate.
  EXPECT_THAT(SplitTabsOrWhitespace("  0.1   2 \r"), ElementsAre("0.1", "2"));
  EXPECT_TRUE(SplitTabsOrWhitespace(" \t ").empty());
}

TEST(Text, JoinPutsTheSeparatorBetweenPartsOnly) {
  EXPECT_EQ(Join({"hip", "knee", "ankle"}), "hip, knee, ankle");
  EXPECT_EQ(Join({"a", "b"}, " | "), "a | b");
  EXPECT_EQ(Join({"only"}), "only");
  EXPECT_EQ(Join({}), "");
  // Empty parts keep their separators, so the count of parts stays readable.
  EXPECT_EQ(Join({"", "b", ""}, ","), ",b,");
}

TEST(Text, JoinOfARangeJoinsTheTextOfEachItem) {
  const std::vector<std::pair<std::string, int>> cameras = {{"cam0", 3}, {"cam1", 12}};
  EXPECT_EQ(Join(cameras, ", ", [](const auto& c) { return c.first + " " + std::to_string(c.second); }),
            "cam0 3, cam1 12");
  const std::set<std::string> keys = {"b", "a"};  // any range: in its own order
  EXPECT_EQ(Join(keys, "/", [](const std::string& k) { return k; }), "a/b");
  const char* const names[] = {"x", "y"};
  EXPECT_EQ(Join(names, "", [](const char* n) { return std::string(n); }), "xy");
  EXPECT_EQ(Join(std::vector<int>{}, ", ", [](int i) { return std::to_string(i); }), "");
}

TEST(Text, CountOfPutsTheNounInTheNumberOfItsCount) {
  EXPECT_EQ(CountOf(1, "marker"), "1 marker");
  EXPECT_EQ(CountOf(0, "marker"), "0 markers");
  EXPECT_EQ(CountOf(2, "excluded (not fitted) marker"), "2 excluded (not fitted) markers");
  EXPECT_EQ(CountOf(-1, "frame"), "-1 frames");
  EXPECT_EQ(CountOf(1, "axis", "axes"), "1 axis");
  EXPECT_EQ(CountOf(3, "axis", "axes"), "3 axes");
}

// Container sizes and other integer types need no cast; an unsigned count prints as itself, also
// beyond the range of long long.
TEST(Text, CountOfTakesEveryIntegerType) {
  const std::vector<int> one = {7};
  EXPECT_EQ(CountOf(one.size(), "marker"), "1 marker");
  EXPECT_EQ(CountOf(std::vector<int>(3).size(), "frame"), "3 frames");
  EXPECT_EQ(CountOf(std::ptrdiff_t{1}, "row"), "1 row");
  EXPECT_EQ(CountOf(static_cast<unsigned char>(2), "tag"), "2 tags");
  EXPECT_EQ(CountOf(18446744073709551615ull, "sample"), "18446744073709551615 samples");
  EXPECT_EQ(CountOf(-9223372036854775807ll - 1, "frame"), "-9223372036854775808 frames");
}

}  // namespace
}  // namespace legtrack
