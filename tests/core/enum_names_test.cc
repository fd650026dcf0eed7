// The enum name tables of core/enum_names.h: both directions, aliases, the list of valid names and
// the bad-input message.
#include "core/enum_names.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::testing::HasSubstr;

enum class Fruit { kApple, kPear, kQuince, kUnlisted };

constexpr EnumName<Fruit> kFruitNames[] = {
    {Fruit::kApple, "apple"},
    {Fruit::kPear, "pear", "the green one"},
    {Fruit::kQuince, "quince"},
    {Fruit::kApple, "malus"},  // an alias: accepted, neither written nor listed
};

TEST(EnumNames, NamesRoundTripAndAliasesParse) {
  for (Fruit f : {Fruit::kApple, Fruit::kPear, Fruit::kQuince}) {
    EXPECT_EQ(FindEnumByName(kFruitNames, EnumToName(kFruitNames, f)), f);
    EXPECT_EQ(EnumFromName(kFruitNames, EnumToName(kFruitNames, f), "fruit", "fruit"), f);
  }
  EXPECT_STREQ(EnumToName(kFruitNames, Fruit::kApple), "apple");  // the first entry, not the alias
  EXPECT_EQ(FindEnumByName(kFruitNames, "malus"), Fruit::kApple);
  EXPECT_EQ(FindEnumByName(kFruitNames, "Apple"), std::nullopt);  // exact names
  EXPECT_EQ(FindEnumByName(kFruitNames, ""), std::nullopt);
  EXPECT_STREQ(EnumToName(kFruitNames, Fruit::kUnlisted), "unknown");
}

TEST(EnumNames, TheTableIsUsableAtCompileTime) {
  static_assert(FindEnumByName(kFruitNames, "pear") == Fruit::kPear);
  static_assert(std::string_view(EnumToName(kFruitNames, Fruit::kQuince)) == "quince");
}

TEST(EnumNames, ListShowsEachValueOnceWithItsMeaning) {
  EXPECT_EQ(EnumNameList(kFruitNames), "apple, pear (the green one), quince");
}

TEST(EnumNames, UnknownNameIsAnInputErrorNamingWhereTheValueAndTheValidNames) {
  EXPECT_THROW(EnumFromName(kFruitNames, "plum", "basket.yaml:3:7 (key 'fruit')", "fruit"), InputError);
  EXPECT_EQ(test::ErrorOf([] { EnumFromName(kFruitNames, "plum", "basket.yaml:3:7 (key 'fruit')", "fruit"); }),
            "basket.yaml:3:7 (key 'fruit'): unknown fruit 'plum'. Use one of: apple, pear (the green one), quince");
  EXPECT_THAT(test::ErrorOf([] { EnumFromName(kFruitNames, "plum", "", "fruit"); }),
              HasSubstr("unknown fruit 'plum'. Use one of: apple"));
}

}  // namespace
}  // namespace legtrack
