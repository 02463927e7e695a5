// The server process killed with SIGKILL mid-session loses at most the last
// ~100 ms batch; on restart the session is interrupted and the file intact. On both backends
// (issue 18): an SQLite file and a PostgreSQL database of tests/pg/pg_server.h.
#include <libpq-fe.h>
#include <netinet/in.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include <gmock/gmock.h>

#include "e2e_util.h"
#include "storage/database.h"
#include "tests/pg/pg_server.h"

namespace democap::e2e {
namespace {

int FreePort() {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

class ServerProcess {
 public:
  ServerProcess(const std::string& db, int port) : address_("127.0.0.1:" + std::to_string(port)) {
    const std::string bin = std::string(DEMOCAP_BINARY_DIR) + "/server/rpc/democap-server";
    pid_ = fork();
    if (pid_ == 0) {
      execl(bin.c_str(), bin.c_str(), "--listen", address_.c_str(), "--db", db.c_str(),
            "--log-level", "warn", static_cast<char*>(nullptr));
      _exit(127);
    }
    channel_ = grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
  }
  ~ServerProcess() { Kill(SIGKILL); }
  bool WaitReady() {
    return channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10));
  }
  int Kill(int sig) {
    if (pid_ <= 0) return -1;
    kill(pid_, sig);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }

 private:
  std::string address_;
  pid_t pid_ = -1;
  std::shared_ptr<grpc::Channel> channel_;
};

// PostgreSQL has no integrity_check to run: *integrity is "ok" when the query succeeds.
std::vector<int64_t> StoredTicksPg(const std::string& url, int64_t session,
                                   std::string* integrity) {
  std::vector<int64_t> ticks;
  PGconn* conn = PQconnectdb(url.c_str());
  const std::string sql =
      "SELECT tick FROM frames WHERE session = " + std::to_string(session) + " ORDER BY tick";
  PGresult* r = PQexec(conn, sql.c_str());
  if (PQresultStatus(r) == PGRES_TUPLES_OK) {
    *integrity = "ok";
    for (int i = 0; i < PQntuples(r); ++i) ticks.push_back(std::stoll(PQgetvalue(r, i, 0)));
  } else {
    *integrity = PQerrorMessage(conn);
  }
  PQclear(r);
  PQfinish(conn);
  return ticks;
}

std::vector<int64_t> StoredTicks(const std::string& db, int64_t session, std::string* integrity) {
  if (storage::IsPostgresUrl(db)) return StoredTicksPg(db, session, integrity);
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(h, "PRAGMA integrity_check", -1, &st, nullptr);
  if (sqlite3_step(st) == SQLITE_ROW)
    *integrity = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  std::vector<int64_t> ticks;
  sqlite3_prepare_v2(h, "SELECT tick FROM frames WHERE session = ? ORDER BY tick", -1, &st,
                     nullptr);
  sqlite3_bind_int64(st, 1, session);
  while (sqlite3_step(st) == SQLITE_ROW) ticks.push_back(sqlite3_column_int64(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(h);
  return ticks;
}

democap::v1::Session GetSession(const std::shared_ptr<grpc::Channel>& ch, const std::string& id) {
  democap::v1::GetSessionRequest req;
  req.set_id(id);
  democap::v1::Session s;
  grpc::ClientContext ctx;
  auto st = democap::v1::SessionService::NewStub(ch)->GetSession(&ctx, req, &s);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return s;
}

// The database of the test's backend: an SQLite file or a new PostgreSQL database.
std::string NewDb(const std::string& backend, const std::filesystem::path& dir,
                  const std::string& name, std::string* why) {
  if (backend == "sqlite") return (dir / (name + ".db")).string();
  return democap::testing::NewPgDatabase(why);
}

class Crash : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("crash");
    std::string why;
    db_ = NewDb(GetParam(), dir_, "democap", &why);
    if (db_.empty() && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_FALSE(db_.empty()) << why;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::string db_;
};

TEST_P(Crash, SigkillLosesAtMostTheLastBatch) {
  const std::string& db = db_;
  auto rec = leap::LoadLeapJson(LeapFile("pinch.json"));
  ASSERT_TRUE(rec.ok());
  ServerProcess server(db, FreePort());
  ASSERT_TRUE(server.WaitReady());
  democap::v1::CreateSessionRequest req;
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(
        democap::v1::SessionService::NewStub(server.channel())->CreateSession(&ctx, req, &s).ok());
  }
  {
    grpc::ClientContext ctx;
    auto stream = democap::v1::TrackerService::NewStub(server.channel())->StreamHands(&ctx);
    std::thread reader([&] {
      democap::v1::HandAck ack;
      while (stream->Read(&ack)) {
      }
    });
    // ~1.3 s of samples at the recording's own rate (a tracker's timing, not a wait).
    const auto start = std::chrono::steady_clock::now();
    for (size_t i = 0; i < 150; ++i) {
      auto f = rec->frames[i].frame;
      f.set_session_id(s.id());
      stream->Write(f);
      std::this_thread::sleep_until(start + std::chrono::microseconds(rec->frames[i].t_us));
    }
    // The ticks the server says it has run, just before the kill: the expectation comes from
    // them, not from the time that passed.
    const int64_t reported = GetSession(server.channel(), s.id()).tick_stats().ticks();
    const int status = server.Kill(SIGKILL);
    EXPECT_TRUE(WIFSIGNALED(status));
    ctx.TryCancel();
    reader.join();
    ASSERT_GT(reported, 25);

    std::string integrity;
    auto ticks = StoredTicks(db, std::stoll(s.id()), &integrity);
    EXPECT_EQ(integrity, "ok");
    ASSERT_FALSE(ticks.empty());
    for (size_t i = 0; i < ticks.size(); ++i) ASSERT_EQ(ticks[i], static_cast<int64_t>(i));
    // At most the last ~100 ms batch (5 ticks) and the one being committed lost.
    EXPECT_GE(static_cast<int64_t>(ticks.size()), reported - 10) << "reported " << reported;
  }
  ServerProcess again(db, FreePort());
  ASSERT_TRUE(again.WaitReady());
  auto after = GetSession(again.channel(), s.id());
  EXPECT_EQ(after.status(), democap::v1::SESSION_STATUS_INTERRUPTED);
  std::string integrity;
  EXPECT_EQ(after.frame_count(),
            static_cast<int64_t>(StoredTicks(db, std::stoll(s.id()), &integrity).size()));
  EXPECT_EQ(integrity, "ok");
}

TEST_P(Crash, SigtermStoresEveryFrameAndMarksLiveSessionsInterrupted) {
  const std::string& db = db_;
  ServerProcess server(db, FreePort());
  ASSERT_TRUE(server.WaitReady());
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    democap::v1::CreateSessionRequest req;
    ASSERT_TRUE(
        democap::v1::SessionService::NewStub(server.channel())->CreateSession(&ctx, req, &s).ok());
  }
  {
    SessionWatcher watcher(server.channel(), s.id());
    ASSERT_TRUE(watcher.WaitForTick(24)) << "25 ticks run";
  }
  const int status = server.Kill(SIGTERM);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::string integrity;
  auto ticks = StoredTicks(db, std::stoll(s.id()), &integrity);
  EXPECT_EQ(integrity, "ok");
  ASSERT_GE(ticks.size(), 25u) << "every tick seen before SIGTERM is stored";
  for (size_t i = 0; i < ticks.size(); ++i) ASSERT_EQ(ticks[i], static_cast<int64_t>(i));
  ServerProcess again(db, FreePort());
  ASSERT_TRUE(again.WaitReady());
  auto after = GetSession(again.channel(), s.id());
  EXPECT_EQ(after.status(), democap::v1::SESSION_STATUS_INTERRUPTED);
  EXPECT_EQ(after.frame_count(), static_cast<int64_t>(ticks.size()));
  EXPECT_TRUE(after.has_tick_stats()) << "a clean shutdown stores the tick figures";
}

// democap-server with a bad --db URL exits 1 within seconds, saying which host and why
// (issue 18 item 1). Returns the exit status (-1: still running after 20 s, then killed) and
// the stderr in *err.
int RunServerToExit(const std::string& db, const std::filesystem::path& dir, std::string* err,
                    double* seconds) {
  const std::string bin = std::string(DEMOCAP_BINARY_DIR) + "/server/rpc/democap-server";
  const std::string log = (dir / "stderr.txt").string();
  const std::string listen = "127.0.0.1:" + std::to_string(FreePort());
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::fopen(log.c_str(), "w");
    if (f) dup2(fileno(f), 2);
    execl(bin.c_str(), bin.c_str(), "--listen", listen.c_str(), "--db", db.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  pid_t done = 0;
  while ((done = waitpid(pid, &status, WNOHANG)) == 0 &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polls the child's exit
  }
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (done == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    return -1;
  }
  std::ifstream in(log);
  err->assign(std::istreambuf_iterator<char>(in), {});
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(ServerStart, BadPostgresUrlsExitOneNamingHostAndCause) {
  const auto dir = MakeTempDir("badurl");
  std::string err;
  double s = 0;
  EXPECT_EQ(RunServerToExit("postgresql://u:secret@127.0.0.1:1/x", dir, &err, &s), 1);
  EXPECT_LT(s, 10);
  EXPECT_THAT(err, ::testing::HasSubstr("127.0.0.1"));
  EXPECT_THAT(err, ::testing::HasSubstr("Connection refused"));
  EXPECT_THAT(err, ::testing::Not(::testing::HasSubstr("secret")));
  std::string why;
  auto* pg = democap::testing::PgServer::Shared(&why);
  if (pg) {
    const std::string url = "postgresql://" + pg->user() +
                            ":wrong@127.0.0.1:" + std::to_string(pg->port()) + "/postgres";
    EXPECT_EQ(RunServerToExit(url, dir, &err, &s), 1);
    EXPECT_LT(s, 10);
    EXPECT_THAT(err, ::testing::HasSubstr("password authentication failed"));
    EXPECT_EQ(RunServerToExit(pg->Url("nosuchdb"), dir, &err, &s), 1);
    EXPECT_THAT(err, ::testing::HasSubstr("\"nosuchdb\" does not exist"));
  } else {
    EXPECT_TRUE(why.starts_with("SKIP")) << why;
  }
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Backends, Crash, ::testing::Values("sqlite", "postgres"),
                         [](const ::testing::TestParamInfo<const char*>& p) {
                           return std::string(p.param);
                         });

}  // namespace
}  // namespace democap::e2e
