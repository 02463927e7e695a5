// Many stations, one archive (issue 18, "Done when"): two capture servers, each with its own
// SQLite file, capture two hands-only sessions of 100+ ticks each while the archive PostgreSQL is
// down (the `democap sync` of a station fails naming host and cause; capture goes on); a sync
// killed with SIGKILL midway leaves nothing in the archive; once the archive is back the real
// `democap sync` of each station (beside its running server) pushes everything once, and an archive
// server (democap-server --db postgresql://..., no trackers) lists all four with their
// stations (`democap session list`) and serves frames and CSV exports byte-equal to the
// stations'.
#include <fcntl.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <gmock/gmock.h>

#include "e2e_util.h"
#include "tests/pg/pg_server.h"

namespace democap::e2e {
namespace {

using ::testing::HasSubstr;

struct CliRun {
  int exit_code = -1;  // -1: killed (signal in `signal`)
  int signal = 0;
  std::string output;  // stdout and stderr
};

// The democap CLI, exec'd by the shell so that its wait status is the CLI's own.
CliRun Democap(const std::string& args, const std::string& env = "") {
  const std::string cmd = env + (env.empty() ? "" : " ") + "exec " +
                          std::string(DEMOCAP_BINARY_DIR) + "/clients/cli/democap " + args +
                          " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 512> buf;
  while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  return r;
}

std::string PgText(const std::string& url, const std::string& sql) {
  PGconn* conn = PQconnectdb(url.c_str());
  std::string out = "error: " + std::string(PQerrorMessage(conn));
  if (PQstatus(conn) == CONNECTION_OK) {
    PGresult* r = PQexec(conn, sql.c_str());
    out = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) > 0 ? PQgetvalue(r, 0, 0)
                                                                   : PQerrorMessage(conn);
    PQclear(r);
  }
  PQfinish(conn);
  return out;
}

// A democap-server in this process and its stubs.
struct Server {
  explicit Server(const std::string& db) {
    rpc::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.db_path = db;
    auto s = rpc::CaptureServer::Start(config);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    if (!s.ok()) return;
    server = std::move(s).value();
    channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
    sessions = democap::v1::SessionService::NewStub(channel);
    tracker = democap::v1::TrackerService::NewStub(channel);
    archive = democap::v1::ArchiveService::NewStub(channel);
  }

  // A hands-only session that ran 100 ticks (no tracker: the frames are the scene's), then
  // ended; its id.
  std::string Capture() {
    democap::v1::CreateSessionRequest req;
    req.set_operator_("ann");
    democap::v1::Session s;
    {
      grpc::ClientContext ctx;
      EXPECT_TRUE(sessions->CreateSession(&ctx, req, &s).ok());
    }
    {
      SessionWatcher watcher(channel, s.id());
      EXPECT_TRUE(watcher.WaitForTick(100).has_value());
    }
    democap::v1::EndSessionRequest end;
    end.set_id(s.id());
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions->EndSession(&ctx, end, &s).ok());
    EXPECT_GT(s.frame_count(), 20);
    return s.id();
  }

  std::string Frames(const std::string& id) {
    democap::v1::GetFramesRequest req;
    req.set_session_id(id);
    grpc::ClientContext ctx;
    auto reader = archive->GetFrames(&ctx, req);
    std::string out;
    democap::v1::Frame f;
    int n = 0;
    while (reader->Read(&f)) out += f.SerializeAsString(), ++n;
    EXPECT_TRUE(reader->Finish().ok());
    return std::to_string(n) + " frames: " + out;
  }
  std::string Csv(const std::string& id) {
    democap::v1::ExportCsvRequest req;
    req.set_session_id(id);
    grpc::ClientContext ctx;
    auto reader = archive->ExportCsv(&ctx, req);
    std::string csv;
    democap::v1::CsvChunk c;
    while (reader->Read(&c)) csv += c.data();
    EXPECT_TRUE(reader->Finish().ok());
    return csv;
  }
  std::vector<democap::v1::Session> List() {
    democap::v1::ListSessionsRequest req;
    democap::v1::ListSessionsResponse resp;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions->ListSessions(&ctx, req, &resp).ok());
    return {resp.sessions().begin(), resp.sessions().end()};
  }

  std::unique_ptr<rpc::CaptureServer> server;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<democap::v1::SessionService::Stub> sessions;
  std::unique_ptr<democap::v1::TrackerService::Stub> tracker;
  std::unique_ptr<democap::v1::ArchiveService::Stub> archive;
};

class ArchiveSync : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    url_ = democap::testing::NewPgDatabase(&why);
    if (url_.empty() && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_FALSE(url_.empty()) << why;
    pg_ = democap::testing::PgServer::Shared(&why);
    ASSERT_NE(pg_, nullptr) << why;
    dir_ = MakeTempDir("archive-sync");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  CliRun Sync(const std::string& station, const std::string& env = "") {
    return Democap("sync --db " + (dir_ / (station + ".db")).string() + " --to " + url_ +
                       " --station " + station,
                   env);
  }

  std::string url_;
  democap::testing::PgServer* pg_ = nullptr;
  std::filesystem::path dir_;
};

TEST_F(ArchiveSync, TwoStationsCaptureWhileTheArchiveIsDownThenSyncOnceAndServeEqualBytes) {
  ASSERT_TRUE(pg_->Stop()) << "the archive down";
  Server a((dir_ / "station-a.db").string()), b((dir_ / "station-b.db").string());
  ASSERT_TRUE(a.server && b.server);
  std::vector<std::pair<std::string, std::string>> captured;  // (station, its session id)
  captured.emplace_back("station-a", a.Capture());
  captured.emplace_back("station-b", b.Capture());

  const CliRun down = Sync("station-a");
  EXPECT_EQ(down.exit_code, 1) << down.output;
  EXPECT_THAT(down.output, HasSubstr("127.0.0.1"));
  EXPECT_THAT(down.output, HasSubstr("port " + std::to_string(pg_->port())));
  EXPECT_THAT(down.output, HasSubstr("Connection refused"));
  EXPECT_THAT(down.output, ::testing::Not(HasSubstr(pg_->password())));
  // The stations keep capturing.
  captured.emplace_back("station-a", a.Capture());
  captured.emplace_back("station-b", b.Capture());

  ASSERT_TRUE(pg_->Resume()) << "the archive back";
  // A sync killed (SIGKILL) after its first frames were sent: nothing of it is visible.
  const CliRun killed = Sync("station-a", "DEMOCAP_TEST_SYNC_KILL_AFTER_FRAMES=10");
  EXPECT_EQ(killed.signal, SIGKILL) << killed.exit_code << ": " << killed.output;
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM sessions"), "0");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM frames"), "0");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM inputs"), "0");

  for (const std::string& station : {std::string("station-a"), std::string("station-b")}) {
    const CliRun synced = Sync(station);
    EXPECT_EQ(synced.exit_code, 0) << synced.output;
    EXPECT_THAT(synced.output, HasSubstr("2 session(s) archived as station '" + station + "'"));
  }
  const CliRun again = Sync("station-a");
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_THAT(again.output, HasSubstr("0 session(s) archived"));
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM sessions"), "4");

  Server archive(url_);
  ASSERT_TRUE(archive.server);
  const CliRun list = Democap("session list --server " + archive.server->address());
  EXPECT_EQ(list.exit_code, 0) << list.output;
  std::map<std::string, int> listed;  // station:id -> rows
  std::istringstream lines(list.output);
  std::string line;
  std::getline(lines, line);
  EXPECT_THAT(line, HasSubstr("STATION"));
  while (std::getline(lines, line)) {
    // The STATION column: station:its id (the assembly column of a hands-only session may be
    // blank, so it is found by its form rather than counted).
    std::istringstream cols(line);
    std::string token, station;
    while (cols >> token)
      if (token.starts_with("station-") && token.find(':') != std::string::npos) station = token;
    ++listed[station];
  }
  std::map<std::string, int> expected;
  for (const auto& [station, id] : captured) ++expected[station + ":" + id];
  EXPECT_EQ(listed, expected) << list.output;

  std::map<std::string, std::string> archive_id;  // station:id -> archive id
  for (const auto& s : archive.List())
    archive_id[s.station() + ":" + s.station_session_id()] = s.id();
  ASSERT_EQ(archive_id.size(), 4u);
  for (const auto& [station, id] : captured) {
    Server& from = station == "station-a" ? a : b;
    const std::string in_archive = archive_id[station + ":" + id];
    SCOPED_TRACE(station + " session " + id + ", archive session " + in_archive);
    EXPECT_EQ(archive.Frames(in_archive), from.Frames(id));
    const std::string csv = from.Csv(id);
    EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 20);
    EXPECT_EQ(archive.Csv(in_archive), csv);
  }
}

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

std::string ReadAll(const std::filesystem::path& file) {
  std::ifstream in(file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// democap-server --archive (the background sync): a station whose archive is down when its
// session ends logs the failure, keeps serving, and pushes the session once the archive is back.
TEST_F(ArchiveSync, TheServersArchiveFlagRetriesWhileTheArchiveIsDownAndCatchesUp) {
  const std::string bin = std::string(DEMOCAP_BINARY_DIR) + "/server/rpc/democap-server";
  {
    // A station flag on an archive: refused at start.
    const std::string cmd =
        "exec " + bin + " --listen 127.0.0.1:0 --db " + url_ + " --archive " + url_ + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    std::array<char, 512> buf;
    while (fgets(buf.data(), buf.size(), p)) out += buf.data();
    const int status = pclose(p);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << out;
    EXPECT_THAT(out, HasSubstr("--archive: needs an SQLite --db"));
  }
  ASSERT_TRUE(pg_->Stop()) << "the archive down";
  const std::string address = "127.0.0.1:" + std::to_string(FreePort());
  const auto log = dir_ / "station-c.log";
  const std::string db = (dir_ / "station-c.db").string();
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(fd, 1);
    dup2(fd, 2);
    execl(bin.c_str(), bin.c_str(), "--listen", address.c_str(), "--db", db.c_str(), "--archive",
          url_.c_str(), "--station", "station-c", static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(pid, 0);
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  ASSERT_TRUE(
      channel->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(20)));
  auto sessions = democap::v1::SessionService::NewStub(channel);
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions->CreateSession(&ctx, democap::v1::CreateSessionRequest(), &s).ok());
  }
  {
    SessionWatcher watcher(channel, s.id());
    ASSERT_TRUE(watcher.WaitForTick(50).has_value());
  }
  {
    democap::v1::EndSessionRequest end;
    end.set_id(s.id());
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions->EndSession(&ctx, end, &s).ok());
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (ReadAll(log).find("archive sync failed") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string down = ReadAll(log);
  EXPECT_THAT(down, HasSubstr("archive sync failed"));
  EXPECT_THAT(down, HasSubstr("Connection refused"));
  EXPECT_THAT(down, ::testing::Not(HasSubstr(pg_->password())));
  ASSERT_TRUE(pg_->Resume()) << "the archive back";
  const std::string count =
      "SELECT count(*) FROM sessions WHERE station = 'station-c' AND station_session_id = " +
      s.id() + " AND frame_count = " + std::to_string(s.frame_count());
  while (PgText(url_, count) != "1" && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(PgText(url_, count), "1") << ReadAll(log);
  EXPECT_THAT(ReadAll(log), HasSubstr("the archive is back"));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadAll(log);
}

}  // namespace
}  // namespace democap::e2e
