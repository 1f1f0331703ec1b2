#include "core/enum_names.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

enum class Colour { kRed, kGreen, kBlue };
constexpr EnumName<Colour> kColourNames[] = {{Colour::kRed, "red"},
                                             {Colour::kGreen, "green"},
                                             {Colour::kGreen, "verde"},
                                             {Colour::kBlue, "blue"}};
constexpr const auto& enum_names(Colour) { return kColourNames; }

enum class Unnamed { kOne };

TEST(EnumNames, ParseAndNameAreInverseAndAnAliasParsesToItsValue) {
  for (const Colour colour : {Colour::kRed, Colour::kGreen, Colour::kBlue})
    EXPECT_EQ(parse_enum<Colour>(enum_name(colour), "colour"), colour);
  EXPECT_EQ(enum_name(Colour::kGreen), "green");  // the first name, not the alias
  EXPECT_EQ(parse_enum<Colour>("verde", "colour"), Colour::kGreen);
  EXPECT_EQ(enum_choices<Colour>(), (std::vector<std::string>{"red", "green", "verde", "blue"}));
}

TEST(EnumNames, AnUnknownNameIsAnErrorListingTheChoices) {
  EXPECT_EQ(mvpose::testing::error_of([] { parse_enum<Colour>("Red", "paint.colour"); }),
            "paint.colour: unknown value 'Red' (red|green|verde|blue)");
  EXPECT_THROW(enum_name(static_cast<Colour>(7)), Error);
}

TEST(EnumNames, OnlyEnumsWithATableHaveNames) {
  EXPECT_TRUE(HasEnumNames<Colour>::value);
  EXPECT_FALSE(HasEnumNames<Unnamed>::value);
  EXPECT_FALSE(HasEnumNames<int>::value);
}

}  // namespace
}  // namespace mvpose::core
