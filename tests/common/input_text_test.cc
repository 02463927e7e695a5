#include "server/common/input_text.h"

#include <gtest/gtest.h>

#include <string>

namespace democap {
namespace {

TEST(QuoteInput, CutsEscapesAndSaysHowLong) {
  EXPECT_EQ(QuoteInput("abc"), "'abc'");
  EXPECT_EQ(QuoteInput(std::string("a\x01'\\\xff", 5)), "'a\\x01\\x27\\x5c\\xff'");
  const std::string big(1 << 20, 'x');
  const std::string q = QuoteInput(big);
  EXPECT_EQ(q, "'" + std::string(kQuoteBytes, 'x') + "' ... (1048576 bytes)");
  EXPECT_LT(q.size(), 64u);
}

TEST(IsValidUtf8, AcceptsUtf8AndRefusesWhatRfc3629Forbids) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("Jos\xc3\xa9 \xe2\x82\xac \xf0\x9f\x96\x90"));  // é € 🖐
  size_t at = 99;
  EXPECT_FALSE(IsValidUtf8("ab\xff", &at));
  EXPECT_EQ(at, 2u);
  EXPECT_FALSE(IsValidUtf8("\xc0\xaf"));          // overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xe0\x80\xaf"));      // overlong, 3 bytes
  EXPECT_FALSE(IsValidUtf8("\xed\xa0\x80"));      // surrogate U+D800
  EXPECT_FALSE(IsValidUtf8("\xf4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\xe2\x82"));          // cut short
  EXPECT_FALSE(IsValidUtf8("\xe2\x28\xa1"));      // bad continuation
  EXPECT_TRUE(IsValidUtf8("\xf4\x8f\xbf\xbf"));   // U+10FFFF itself
}

TEST(CheckText, NamesTheFieldAndTheCause) {
  EXPECT_TRUE(CheckText("Ada", "operator").ok());
  Status s = CheckText("A\xffz", "operator");
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_EQ(s.message(), "operator: not valid UTF-8 (byte 1 of 'A\\xffz')");
  Status l = CheckText(std::string(201, 'n'), "name");
  EXPECT_EQ(l.code(), Code::kInvalidArgument);
  EXPECT_EQ(l.message().rfind("name: 201 bytes, longer than 200", 0), 0u) << l.message();
  EXPECT_TRUE(CheckText(std::string(200, 'n'), "name").ok());
}

TEST(ParseSessionId, OnlyCanonicalDecimal) {
  EXPECT_EQ(*ParseSessionId("1", "id"), 1);
  EXPECT_EQ(*ParseSessionId("9223372036854775807", "id"), 9223372036854775807LL);
  for (const char* bad : {"", "0", "01", "+1", " 1", "1 ", "-1", "1e3", "0x10", "abc",
                          "9223372036854775808", "12345678901234567890"}) {
    auto r = ParseSessionId(bad, "session_id");
    ASSERT_FALSE(r.ok()) << "'" << bad << "'";
    EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
    EXPECT_EQ(r.status().message().rfind("session_id: ", 0), 0u) << r.status().message();
  }
  auto huge = ParseSessionId(std::string(70000, '7'), "id");
  ASSERT_FALSE(huge.ok());
  EXPECT_LT(huge.status().message().size(), 300u) << huge.status().message();
  EXPECT_NE(huge.status().message().find("(70000 bytes)"), std::string::npos);
}

}  // namespace
}  // namespace democap
