#include "server/common/flags.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace democap {
namespace {

Flags ServerLike() {
  Flags f("t [options]", "test");
  f.Add("listen", "ADDR", "127.0.0.1:50051", "address");
  f.Add("max-sessions", "N", "64", "cap");
  f.Add("insecure-remote", "", "", "switch");
  return f;
}

TEST(FlagsConfigText, ReadsLinesAndCommandLineWins) {
  Flags f = ServerLike();
  std::vector<std::string> args{"t", "--listen=0.0.0.0:1"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  ASSERT_TRUE(f.Parse(static_cast<int>(argv.size()), argv.data()).ok());
  const Status st = f.LoadConfigText(
      "# comment\n  listen = 10.0.0.1:2\r\nmax-sessions=8 # cap\n\ninsecure-remote = true",
      "x.conf");
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(f.Get("listen"), "0.0.0.0:1");
  EXPECT_EQ(f.GetInt("max-sessions").value(), 8);
  EXPECT_TRUE(f.GetBool("insecure-remote"));
}

TEST(FlagsConfigText, NamesTheFileAndLine) {
  Flags f = ServerLike();
  Status st = f.LoadConfigText("listen = a\n\nbogus = 1\n", "x.conf");
  EXPECT_EQ(st.code(), Code::kInvalidArgument);
  EXPECT_EQ(st.message(), "x.conf:3: unknown option 'bogus'");
  st = f.LoadConfigText("listen\n", "y.conf");
  EXPECT_EQ(st.message(), "y.conf:1: expected 'name = value'");
  EXPECT_EQ(f.LoadConfigFile("/nonexistent/democap.conf").code(), Code::kNotFound);
}

}  // namespace
}  // namespace democap
