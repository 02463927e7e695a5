// The tokens file and the role table of server/rpc/auth (no server): a
// minted token verifies and a changed one does not, the file round-trips and
// its errors name the line, every method of proto/ has a need, and each
// role gets exactly what docs/security.md's table says.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/audit.grpc.pb.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "e2e_util.h"
#include "server/rpc/auth/authorizer.h"
#include "server/rpc/auth/tokens.h"

namespace democap::rpc::auth {
namespace {

TEST(Tokens, MintVerifyAndFileRoundTrip) {
  const auto dir = e2e::MakeTempDir("tokens");
  const std::string path = (dir / "tokens").string();
  TokenEntry e;
  e.name = "tracker-3";
  e.role = Role::kTracker;
  ASSERT_TRUE(ParseSessionList("3,12", &e).ok());
  auto token = MintToken(&e, 2000);
  ASSERT_TRUE(token.ok());
  ASSERT_EQ(token->rfind("tracker-3.", 0), 0u);
  EXPECT_EQ(token->size(), std::string("tracker-3.").size() + 64);
  ASSERT_TRUE(AppendToken(path, e).ok());
  EXPECT_EQ(std::filesystem::status(path).permissions(),
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  EXPECT_EQ(AppendToken(path, e).code(), Code::kAlreadyExists);
  auto loaded = LoadTokens(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ASSERT_EQ(loaded->size(), 1u);
  const TokenEntry& l = (*loaded)[0];
  EXPECT_EQ(l.role, Role::kTracker);
  EXPECT_FALSE(l.all_sessions);
  EXPECT_EQ(l.sessions, (std::set<int64_t>{3, 12}));
  const std::string secret = token->substr(token->find('.') + 1);
  EXPECT_TRUE(VerifySecret(l, secret));
  std::string wrong = secret;
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  EXPECT_FALSE(VerifySecret(l, wrong));
  // The secret is not in the file.
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text.find(secret), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Tokens, BadLinesNameTheLine) {
  const auto dir = e2e::MakeTempDir("badtokens");
  const std::string path = (dir / "tokens").string();
  const auto expect = [&](const std::string& line, const std::string& what) {
    std::ofstream(path) << "# comment\n" << line << "\n";
    auto r = LoadTokens(path);
    ASSERT_FALSE(r.ok()) << line;
    EXPECT_NE(r.status().message().find(path + ":2: "), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status().message();
  };
  const std::string hex16(32, 'a'), hex32(64, 'b');
  expect("a viewer * 100000 " + hex16, "expected NAME ROLE");
  expect("a king * 100000 " + hex16 + " " + hex32, "must be tracker, viewer");
  expect("a/b viewer * 100000 " + hex16 + " " + hex32, "only letters");
  expect("a tracker 01 100000 " + hex16 + " " + hex32, "sessions");
  expect("a viewer * 10 " + hex16 + " " + hex32, "ITERATIONS");
  expect("a viewer * 100000 " + hex16 + " zz", "not hex");
  std::filesystem::remove_all(dir);
}

// Every RPC of proto/democap/v1 is in the table (a missing one would need admin).
TEST(Authorizer, EveryMethodHasItsNeed) {
  int methods = 0;
  for (const auto* file :
       {democap::v1::Session::descriptor()->file(), democap::v1::HandAck::descriptor()->file(),
        democap::v1::SubscribeRequest::descriptor()->file(),
        democap::v1::GetFramesRequest::descriptor()->file(),
        democap::v1::RobotProgram::descriptor()->file(),
        democap::v1::ListAuditRequest::descriptor()->file()})
    for (int s = 0; s < file->service_count(); ++s) {
      const auto* service = file->service(s);
      for (int i = 0; i < service->method_count(); ++i, ++methods) {
        const std::string m = "/" + service->full_name() + "/" + service->method(i)->name();
        const bool admin_only = m.ends_with("/DeleteSession") || m.ends_with("/ListAudit");
        EXPECT_EQ(NeedOf(m) == Need::kAdmin, admin_only) << m;
      }
    }
  EXPECT_GE(methods, 20);  // the RPCs of proto/democap/v1 today
  EXPECT_EQ(NeedOf("/democap.v1.SessionService/EndSession"), Need::kOperate);
  EXPECT_EQ(NeedOf("/democap.v1.ArchiveService/Resimulate"), Need::kOperate);
  EXPECT_EQ(NeedOf("/democap.v1.ArchiveService/GetFrames"), Need::kRead);
  EXPECT_EQ(NeedOf("/democap.v1.TrackerService/StreamHands"), Need::kStream);
  EXPECT_EQ(NeedOf("/unknown.Service/Method"), Need::kAdmin);
  EXPECT_EQ(NeedOf("/grpc.health.v1.Health/Check"), Need::kNone);
}

TEST(Authorizer, RolesTable) {
  // Rows: tracker, viewer, operator, admin; columns: session, stream, read, operate, admin.
  const bool table[4][5] = {{1, 1, 0, 0, 0}, {1, 0, 1, 0, 0}, {1, 1, 1, 1, 0}, {1, 1, 1, 1, 1}};
  const Need needs[5] = {Need::kSession, Need::kStream, Need::kRead, Need::kOperate, Need::kAdmin};
  const Role roles[4] = {Role::kTracker, Role::kViewer, Role::kOperator, Role::kAdmin};
  for (int r = 0; r < 4; ++r)
    for (int n = 0; n < 5; ++n)
      EXPECT_EQ(Allows(roles[r], needs[n]), table[r][n]) << RoleName(roles[r]) << " " << n;
}

}  // namespace
}  // namespace democap::rpc::auth
