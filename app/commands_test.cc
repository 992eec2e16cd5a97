// The command line's own parsing: numbers are checked whole, and a bad one is named by its option.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "app/commands.h"
#include "core/util/error.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(CommandLine, NumbersParseWhole) {
  EXPECT_DOUBLE_EQ(ParseDouble("0.01", "--alpha"), 0.01);
  EXPECT_DOUBLE_EQ(ParseDouble("-2.5e-3", "--x"), -2.5e-3);
  EXPECT_EQ(ParseInt("20", "--trials"), 20);
  EXPECT_EQ(ParseInt("-3", "--n"), -3);
}

TEST(CommandLine, BadNumbersNameTheOptionAndTheText) {
  EXPECT_THAT(ErrorOf([] { ParseDouble("x", "--alpha"); }), HasSubstr("--alpha: expected a number, got 'x'"));
  EXPECT_THAT(ErrorOf([] { ParseDouble("0.01x", "--alpha"); }), HasSubstr("got '0.01x'"));
  EXPECT_THAT(ErrorOf([] { ParseDouble("", "--alpha"); }), HasSubstr("--alpha"));
  EXPECT_THAT(ErrorOf([] { ParseInt("2.5", "--trials"); }), HasSubstr("--trials: expected a whole number, got '2.5'"));
  EXPECT_THAT(ErrorOf([] { ParseInt("99999999999", "--trials"); }), HasSubstr("--trials"));
  // Through the commands: the option named, not "stod".
  EXPECT_THAT(ErrorOf([] { CmdDiscover({"--data", "/nonexistent", "--out", "/tmp/x", "--alpha", "x"}); }),
              HasSubstr("--alpha: expected a number"));
  EXPECT_THAT(ErrorOf([] { CmdStudy({"--scenario", std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/effects/none.yaml",
                                     "--trials", "2x"}); }),
              HasSubstr("--trials: expected a whole number, got '2x'"));
}

TEST(CommandLine, ArgsGiveFallbacksAndNumbers) {
  const Args a = ParseArgs({"--trials", "7", "--alpha", "0.5", "--quiet"}, {"--trials", "--alpha", "--out"}, {"--quiet"}, "t");
  EXPECT_EQ(a.GetInt("--trials", 1), 7);
  EXPECT_DOUBLE_EQ(a.GetDouble("--alpha", 0.01), 0.5);
  EXPECT_DOUBLE_EQ(a.GetDouble("--missing", 0.25), 0.25);
  EXPECT_TRUE(a.Has("--quiet"));
}

}  // namespace
}  // namespace vical
