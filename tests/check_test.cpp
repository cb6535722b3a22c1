// LB_CHECK and the error kinds of error.h.
#include <string>

#include <gtest/gtest.h>

#include <lightbake/error.h>

#include "core/check.h"

namespace {

using lightbake::CheckFailure;

int checkedHalf(int even) {
  LB_CHECK(even % 2 == 0) << "expected an even number, got " << even;
  return even / 2;
}

TEST(Check, PassingCheckDoesNothingAndSkipsTheMessage) {
  int formatted = 0;
  auto count = [&] { return ++formatted; };
  LB_CHECK(1 + 1 == 2) << "never formatted " << count();
  EXPECT_EQ(formatted, 0);
  EXPECT_EQ(checkedHalf(8), 4);
}

TEST(Check, FailingCheckThrowsFileLineConditionAndMessage) {
  try {
    checkedHalf(7);
    FAIL() << "no throw";
  } catch (const CheckFailure& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("check_test.cpp:"), std::string::npos) << what;
    EXPECT_NE(what.find("check failed: even % 2 == 0"), std::string::npos) << what;
    EXPECT_NE(what.find(": expected an even number, got 7"), std::string::npos) << what;
  }
}

TEST(Check, WithoutMessage) {
  try {
    LB_CHECK(false);
    FAIL() << "no throw";
  } catch (const CheckFailure& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.substr(what.size() - std::string("check failed: false").size()),
              "check failed: false");
  }
}

// The macro's own if/else must not capture an else that follows it.
TEST(Check, ElseStaysWithTheCallersIf) {
  int branch = 0;
  const bool outer = false;
  if (outer)
    LB_CHECK(true) << "unused";
  else
    branch = 2;
  EXPECT_EQ(branch, 2);
}

// A check failure is a bug, not bad input: callers that catch lightbake::Error do not catch it.
TEST(Check, IsNotAnInputError) {
  bool caughtAsError = false, caughtAsCheck = false;
  try {
    try {
      LB_CHECK(false) << "bug";
    } catch (const lightbake::Error&) {
      caughtAsError = true;
    }
  } catch (const CheckFailure&) {
    caughtAsCheck = true;
  }
  EXPECT_FALSE(caughtAsError);
  EXPECT_TRUE(caughtAsCheck);
}

TEST(Errors, OptionsErrorIsAnErrorNamingItsField) {
  try {
    throw lightbake::OptionsError("PackOptions::padding", "too wide");
  } catch (const lightbake::Error& e) {
    const auto* options = dynamic_cast<const lightbake::OptionsError*>(&e);
    ASSERT_NE(options, nullptr);
    EXPECT_EQ(options->option, "PackOptions::padding");
    EXPECT_STREQ(e.what(), "too wide");
  }
}

}  // namespace
