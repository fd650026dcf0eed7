#include "core/text.h"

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

}  // namespace
}  // namespace legtrack
