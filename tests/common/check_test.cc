// DEMOCAP_CHECK runs in every build type: a false condition prints
// file:line, the condition and the streamed values, and aborts; so does
// Result::value() on an error, with the status.
#include <gtest/gtest.h>

#include "server/common/status.h"

namespace democap {
namespace {

TEST(CheckDeathTest, FalseConditionPrintsWhereWhatAndValuesAndAborts) {
  const int parts = 3;
  EXPECT_DEATH(DEMOCAP_CHECK(parts == 4) << "parts = " << parts,
               "check_test\\.cc:[0-9]+: check failed: parts == 4: parts = 3");
}

TEST(CheckDeathTest, ValueOfAnErrorResultAbortsWithItsStatus) {
  Result<int> r = NotFound("session 42: no such session");
  EXPECT_DEATH(static_cast<void>(r.value()),
               "value\\(\\) of an error: NOT_FOUND: session 42: no such session");
  EXPECT_DEATH(static_cast<void>(*r), "NOT_FOUND: session 42");
}

TEST(Check, TrueConditionEvaluatesNothingElse) {
  int streamed = 0;
  DEMOCAP_CHECK(1 + 1 == 2) << ++streamed;
  EXPECT_EQ(streamed, 0);
  Result<int> r = 7;
  EXPECT_EQ(r.value(), 7);
}

}  // namespace
}  // namespace democap
