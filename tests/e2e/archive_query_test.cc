// Which assembly exactly, and queries over the archive (issue 16), through a real server, its
// database (both backends, backend_fixture.h: an SQLite file, a PostgreSQL database) and the
// real `democap` CLI:
// - a session stores its assembly's content hash and the server version; after the airplane's
//   spec is edited (in a temporary copy of the catalog) `democap resim` and ExtractPlan refuse
//   with both hashes named, --allow-changed goes on, undoing the edit makes resim pass again;
// - one complete and one abandoned airplane capture: `session list --complete` lists exactly
//   the complete one, --min-mates both, `democap events --type ASSEMBLED` their mates; bad
//   filters are exit 2 naming the flag, INVALID_ARGUMENT naming the field.
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/e2e/backend_fixture.h"

namespace democap::e2e {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

class ArchiveQuery : public BackendFixture {
 protected:
  void SetUp() override {
    ChooseBackend();
    if (IsSkipped() || HasFatalFailure()) return;
    dir_ = MakeTempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    // The server reads a copy, so the test may edit it; never the repository's catalog.
    fs::create_directories(Spec().parent_path());
    fs::copy(fs::path(DEMOCAP_SOURCE_DIR) / "server/catalog/airplane", Spec().parent_path(),
             fs::copy_options::recursive);
    StartServer();
  }
  void ConfigHook(rpc::ServerConfig* c) override { c->catalog_dir = (dir_ / "catalog").string(); }
  fs::path Spec() const { return dir_ / "catalog/airplane/assembly.textproto"; }
  void Restart() {
    server_.reset();
    StartServer();
  }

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
  // The last line the command printed (`record` prints the session id last).
  static std::string LastLine(const std::string& out) {
    std::string s = out;
    while (!s.empty() && s.back() == '\n') s.pop_back();
    return s.substr(s.rfind('\n') == std::string::npos ? 0 : s.rfind('\n') + 1);
  }
  democap::v1::Session Get(const std::string& id) {
    democap::v1::GetSessionRequest req;
    req.set_id(id);
    democap::v1::Session s;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->GetSession(&ctx, req, &s).ok());
    return s;
  }
  std::string AssemblyHash() {
    democap::v1::GetAssemblyRequest req;
    req.set_name("airplane");
    democap::v1::Assembly a;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->GetAssembly(&ctx, req, &a).ok());
    return a.content_hash();
  }
  // Session ids listed by `democap session list ARGS` (first column, header skipped).
  std::vector<std::string> ListIds(const std::string& args) {
    const CliRun r = Democap("session list " + args);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    std::vector<std::string> ids;
    std::istringstream lines(r.output);
    std::string line;
    std::getline(lines, line);
    while (std::getline(lines, line)) ids.push_back(line.substr(0, line.find(' ')));
    return ids;
  }
};

TEST_P(ArchiveQuery, AChangedAssemblyRefusesResimAndPlanNamingBothHashesUntilUndone) {
  const std::string hash = AssemblyHash();
  ASSERT_EQ(hash.size(), 16u);
  democap::v1::CreateSessionRequest req;
  req.set_assembly("airplane");
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  EXPECT_EQ(s.assembly_hash(), hash);  // live
  {
    SessionWatcher watch(channel_, s.id());
    ASSERT_TRUE(watch.WaitForTick(10));
  }
  EndSession(s.id());
  const democap::v1::Session stored = Get(s.id());
  EXPECT_EQ(stored.assembly_hash(), hash);
  EXPECT_EQ(stored.server_version(), DEMOCAP_VERSION_FOR_TEST);
  EXPECT_EQ(stored.mates_total(), 4);
  EXPECT_EQ(stored.mates_assembled(), 0);
  const CliRun show = Democap("session show " + s.id());
  EXPECT_NE(show.output.find("hash:       " + hash), std::string::npos) << show.output;
  EXPECT_NE(show.output.find("server:     " DEMOCAP_VERSION_FOR_TEST), std::string::npos)
      << show.output;
  EXPECT_NE(show.output.find("mates:      0 of 4 assembled"), std::string::npos) << show.output;

  // Edit the spec: a description is enough, it is part of what the hash covers.
  std::string original;
  {
    std::ifstream in(Spec());
    original.assign(std::istreambuf_iterator<char>(in), {});
  }
  {
    std::string changed = original;
    const auto at = changed.find("description: \"Toy airplane");
    ASSERT_NE(at, std::string::npos);
    changed.insert(at + std::string("description: \"").size(), "Edited ");
    std::ofstream(Spec()) << changed;
  }
  Restart();
  const std::string now = AssemblyHash();
  ASSERT_NE(now, hash);

  const CliRun refused = Democap("resim " + s.id());
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("FAILED_PRECONDITION"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find(hash), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find(now), std::string::npos) << refused.output;
  {
    democap::v1::ExtractPlanRequest plan;
    plan.set_session_id(s.id());
    democap::v1::AssemblyPlan out;
    grpc::ClientContext ctx;
    const auto st = archive_->ExtractPlan(&ctx, plan, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
    EXPECT_NE(st.error_message().find(hash), std::string::npos) << st.error_message();
    EXPECT_NE(st.error_message().find(now), std::string::npos) << st.error_message();
    // Asked to go on, it is no longer the hash that stops it (a session without a step may
    // have no plan: any other outcome is fine here).
    plan.set_allow_changed_assembly(true);
    grpc::ClientContext ctx2;
    const auto st2 = archive_->ExtractPlan(&ctx2, plan, &out);
    EXPECT_EQ(st2.error_message().find(hash), std::string::npos) << st2.error_message();
  }
  const CliRun forced = Democap("resim " + s.id() + " --allow-changed --json");
  EXPECT_EQ(forced.exit_code, 0) << forced.output;
  const std::string key = "\"new_session_id\":\"";
  const size_t at = forced.output.find(key);
  ASSERT_NE(at, std::string::npos) << forced.output;
  const std::string resim_id = forced.output.substr(
      at + key.size(), forced.output.find('"', at + key.size()) - at - key.size());
  // The re-simulation ran with the assembly as it is now, and says so.
  EXPECT_EQ(Get(resim_id).assembly_hash(), now) << forced.output;

  std::ofstream(Spec()) << original;  // undo
  Restart();
  ASSERT_EQ(AssemblyHash(), hash);
  const CliRun passes = Democap("resim " + s.id());
  EXPECT_EQ(passes.exit_code, 0) << passes.output;
  EXPECT_NE(passes.output.find("identical to the original"), std::string::npos) << passes.output;
}

TEST_P(ArchiveQuery, CompleteListsExactlyTheCompleteCaptureAndEventsSpanSessions) {
  const CliRun complete =
      Democap("record --assembly airplane --source synthetic:airplane --speed 3 --operator ann");
  ASSERT_EQ(complete.exit_code, 0) << complete.output;
  const std::string full = LastLine(complete.output);
  // Abandoned after two of the four mates.
  const CliRun partial = Democap(
      "record --assembly airplane --source synthetic:airplane --speed 3 --order bu_bl,wt_bu");
  ASSERT_EQ(partial.exit_code, 0) << partial.output;
  const std::string half = LastLine(partial.output);
  ASSERT_EQ(Get(full).mates_assembled(), 4) << complete.output;
  ASSERT_EQ(Get(half).mates_assembled(), 2) << partial.output;
  const std::string hash = Get(full).assembly_hash();

  EXPECT_EQ(ListIds("--complete"), std::vector<std::string>{full});
  EXPECT_EQ(ListIds("--min-mates 2"), (std::vector<std::string>{half, full}));
  EXPECT_EQ(ListIds("--min-mates 3"), std::vector<std::string>{full});
  EXPECT_EQ(ListIds("--hash " + hash), (std::vector<std::string>{half, full}));
  EXPECT_TRUE(ListIds("--hash 0000000000000000").empty());
  const int64_t longest = std::max(Get(full).frame_count(), Get(half).frame_count());
  EXPECT_EQ(ListIds("--min-duration " + std::to_string(longest * 0.02 + 0.01)).size(), 0u);
  EXPECT_EQ(ListIds("--max-duration " + std::to_string(longest * 0.02)).size(), 2u);

  // Events across both sessions, oldest first: four mates of one, two of the other.
  const CliRun events = Democap("events --type ASSEMBLED --assembly airplane --json");
  ASSERT_EQ(events.exit_code, 0) << events.output;
  democap::v1::QueryEventsRequest q;
  q.add_kinds(democap::v1::EVENT_KIND_ASSEMBLED);
  q.set_assembly("airplane");
  q.set_page_size(4);
  democap::v1::QueryEventsResponse page;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->QueryEvents(&ctx, q, &page).ok());
  }
  ASSERT_EQ(page.events_size(), 4);
  for (const auto& hit : page.events()) {
    EXPECT_EQ(hit.session_id(), full);
    EXPECT_EQ(hit.event().kind(), democap::v1::EVENT_KIND_ASSEMBLED);
    EXPECT_GT(hit.time().seconds(), 1'700'000'000);  // the tick's wall time
  }
  ASSERT_FALSE(page.next_page_token().empty());
  q.set_page_token(page.next_page_token());
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->QueryEvents(&ctx, q, &page).ok());
  }
  ASSERT_EQ(page.events_size(), 2);
  EXPECT_EQ(page.events(0).session_id(), half);
  EXPECT_EQ(page.events(0).event().mate(), "bu_bl");
  EXPECT_EQ(page.events(1).event().mate(), "wt_bu");
  EXPECT_TRUE(page.next_page_token().empty());
  EXPECT_NE(events.output.find("\"mate\":\"wt_bu\""), std::string::npos) << events.output;
  const CliRun none = Democap("events --type REFUSED --assembly airplane");
  EXPECT_EQ(none.exit_code, 0) << none.output;
  EXPECT_EQ(none.output.find(full + " "), std::string::npos) << none.output;

  // Bad filters: exit 2 naming the flag (before any RPC), INVALID_ARGUMENT naming the field.
  for (const auto& [args, flag] : {
           std::pair{"events --type BOGUS", "--type"},
           std::pair{"events --since 2026-13-99", "--since"},
           std::pair{"events --since yesterday", "--since"},
           std::pair{"session list --since 18/12/2026", "--since"},
           std::pair{"session list --min-mates -1", "--min-mates"},
           std::pair{"session list --min-duration -5", "--min-duration"},
           std::pair{"session list --max-duration x", "--max-duration"},
       }) {
    SCOPED_TRACE(args);
    const CliRun r = Democap(args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(std::string(": ") + flag + ":"), std::string::npos) << r.output;
  }
  {
    democap::v1::ListSessionsRequest bad;
    bad.set_min_mates_assembled(-1);
    democap::v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    const auto st = sessions_->ListSessions(&ctx, bad, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message().rfind("min_mates_assembled: ", 0), 0u) << st.error_message();
  }
  {
    democap::v1::ListSessionsRequest bad;
    bad.set_min_duration_s(10);
    bad.set_max_duration_s(5);
    democap::v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    const auto st = sessions_->ListSessions(&ctx, bad, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message().rfind("max_duration_s: ", 0), 0u) << st.error_message();
  }
  {
    democap::v1::QueryEventsRequest bad;
    bad.add_kinds(democap::v1::EVENT_KIND_GRASP);
    bad.add_kinds(static_cast<democap::v1::EventKind>(99));
    democap::v1::QueryEventsResponse out;
    grpc::ClientContext ctx;
    const auto st = archive_->QueryEvents(&ctx, bad, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message().rfind("kinds[1]: ", 0), 0u) << st.error_message();
  }
  {
    democap::v1::QueryEventsRequest bad;
    bad.mutable_after()->set_seconds(100);
    bad.mutable_before()->set_seconds(50);
    democap::v1::QueryEventsResponse out;
    grpc::ClientContext ctx;
    const auto st = archive_->QueryEvents(&ctx, bad, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message().rfind("before: ", 0), 0u) << st.error_message();
  }
}

DEMOCAP_ON_BOTH_BACKENDS(ArchiveQuery);

}  // namespace
}  // namespace democap::e2e
