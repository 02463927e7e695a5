// `democap record` through a real server: a usage error in the source's
// options is reported naming the flag, exits 2 and creates no session; a
// valid short recording creates, fills and ends exactly one.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include "e2e_util.h"

namespace democap::e2e {
namespace {

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

class CliRecord : public ServerFixture {
 protected:
  CliRun Democap(const std::string& args) {
    const std::string cmd = std::string(DEMOCAP_BINARY_DIR) + "/clients/cli/democap " + args +
                            " --server " + server_->address() + " 2>&1";
    CliRun r;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    std::array<char, 512> buf;
    while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  }
  int SessionCount() {
    democap::v1::ListSessionsRequest req;
    democap::v1::ListSessionsResponse resp;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->ListSessions(&ctx, req, &resp).ok());
    return resp.sessions_size();
  }
};

TEST_F(CliRecord, AUsageErrorNamesTheFlagAndCreatesNoSession) {
  const std::string leap = "--source leap-json:" + LeapFile("pinch.json");
  for (const auto& [args, flag] : {
           std::pair{"--source synthetic:cube --unchecked-order", "--unchecked-order"},
           std::pair{"--source synthetic:cube --speed 0", "--speed"},
           std::pair{"--source synthetic:cube --hands three", "--hands"},
           std::pair{"--source synthetic:cube --tremor 50", "--tremor"},
           std::pair{"--source bogus:x", "--source"},
       }) {
    SCOPED_TRACE(args);
    const CliRun r = Democap(std::string("record --assembly hands-only ") + args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(std::string("democap record: ") + flag + ":"), std::string::npos)
        << r.output;
  }
  const CliRun leap_bad = Democap("record --assembly hands-only " + leap + " --duration -1");
  EXPECT_EQ(leap_bad.exit_code, 2) << leap_bad.output;
  EXPECT_NE(leap_bad.output.find("--duration"), std::string::npos) << leap_bad.output;
  EXPECT_EQ(SessionCount(), 0) << "a usage error created a session";

  const CliRun ok = Democap("record --assembly hands-only " + leap + " --speed 4");
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_EQ(SessionCount(), 1);
  democap::v1::ListSessionsRequest req;
  democap::v1::ListSessionsResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(sessions_->ListSessions(&ctx, req, &resp).ok());
  ASSERT_EQ(resp.sessions_size(), 1);
  EXPECT_EQ(resp.sessions(0).status(), democap::v1::SESSION_STATUS_ENDED);
  EXPECT_GT(resp.sessions(0).frame_count(), 10);
  // The last line printed is the session's id.
  EXPECT_NE(ok.output.find(resp.sessions(0).id() + "\n"), std::string::npos) << ok.output;
}

}  // namespace
}  // namespace democap::e2e
