// A read-only archive server (issue 18; docs/scale-out.md "Read replicas for query load"):
// democap-server --db postgresql://… --read-only on a PostgreSQL role that may only SELECT (what
// a hot-standby replica allows) serves the queries and exports of what a read-write server
// stored, byte for byte, without trying to write: it runs no migration, marks no live session
// interrupted, stores no audit row; CreateSession, Resimulate and DeleteSession are
// FAILED_PRECONDITION naming --read-only. The same role without --read-only cannot open it.
#include <libpq-fe.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>

#include <gmock/gmock.h>

#include "storage/database.h"
#include "tests/e2e/e2e_util.h"
#include "tests/pg/pg_server.h"

namespace democap::e2e {
namespace {

using ::testing::HasSubstr;

// Runs `sql` on `url` as its user; "" on success, else the error.
std::string Exec(const std::string& url, const std::string& sql) {
  PGconn* conn = PQconnectdb(url.c_str());
  std::string error;
  if (PQstatus(conn) != CONNECTION_OK) {
    error = PQerrorMessage(conn);
  } else {
    PGresult* r = PQexec(conn, sql.c_str());
    if (PQresultStatus(r) != PGRES_COMMAND_OK && PQresultStatus(r) != PGRES_TUPLES_OK)
      error = PQresultErrorMessage(r);
    PQclear(r);
  }
  PQfinish(conn);
  return error;
}

// What one server says about a stored session, for comparing two servers.
struct Served {
  std::string session, frames, csv, events;
};

class ReadOnlyArchive : public ServerFixture {
 protected:
  void SetUp() override {
    std::string why;
    pg_ = democap::testing::PgServer::Shared(&why);
    if (!pg_ && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_TRUE(pg_) << why;
    db_url_ = pg_->NewDatabase();
    ASSERT_FALSE(db_url_.empty());
    ServerFixture::SetUp();  // the read-write server: a station's or the primary's
  }

  // A role that may connect and SELECT every table of the database (its frames partitions
  // included, through the parent), nothing else; its URL.
  std::string SelectOnlyRole() {
    const std::string db = db_url_.substr(db_url_.rfind('/') + 1);
    const std::string role = "reader_" + std::to_string(getpid());
    for (const std::string& sql : {"CREATE ROLE " + role + " LOGIN PASSWORD 'reader-pw'",
                                   "GRANT CONNECT ON DATABASE " + db + " TO " + role,
                                   "GRANT USAGE ON SCHEMA public TO " + role,
                                   "GRANT SELECT ON ALL TABLES IN SCHEMA public TO " + role}) {
      const std::string error = Exec(db_url_, sql);
      EXPECT_EQ(error, "") << sql;
    }
    return "postgresql://" + role + ":reader-pw@127.0.0.1:" + std::to_string(pg_->port()) + "/" +
           db;
  }

  static Served Serve(const std::shared_ptr<grpc::Channel>& channel, const std::string& id) {
    auto sessions = democap::v1::SessionService::NewStub(channel);
    auto archive = democap::v1::ArchiveService::NewStub(channel);
    Served out;
    {
      democap::v1::GetSessionRequest req;
      req.set_id(id);
      democap::v1::Session s;
      grpc::ClientContext ctx;
      const auto st = sessions->GetSession(&ctx, req, &s);
      EXPECT_TRUE(st.ok()) << st.error_message();
      out.session = s.SerializeAsString();
    }
    {
      democap::v1::GetFramesRequest req;
      req.set_session_id(id);
      grpc::ClientContext ctx;
      auto reader = archive->GetFrames(&ctx, req);
      democap::v1::Frame f;
      while (reader->Read(&f)) out.frames += f.SerializeAsString();
      const auto st = reader->Finish();
      EXPECT_TRUE(st.ok()) << st.error_message();
    }
    {
      democap::v1::ExportCsvRequest req;
      req.set_session_id(id);
      grpc::ClientContext ctx;
      auto reader = archive->ExportCsv(&ctx, req);
      democap::v1::CsvChunk c;
      while (reader->Read(&c)) out.csv += c.data();
      const auto st = reader->Finish();
      EXPECT_TRUE(st.ok()) << st.error_message();
    }
    {
      democap::v1::GetEventsRequest req;
      req.set_session_id(id);
      democap::v1::GetEventsResponse resp;
      grpc::ClientContext ctx;
      const auto st = archive->GetEvents(&ctx, req, &resp);
      EXPECT_TRUE(st.ok()) << st.error_message();
      out.events = resp.SerializeAsString();
    }
    return out;
  }

  // Read-only itself: a read-write open would mark the live session interrupted.
  int64_t AuditRows() {
    auto db = storage::Database::Open(db_url_, {.read_only = true});
    EXPECT_TRUE(db.ok()) << db.status().ToString();
    if (!db.ok()) return -1;
    auto rows = (*db)->ListAudit(0, 10000);
    return rows.ok() ? static_cast<int64_t>(rows->size()) : -1;
  }

  democap::testing::PgServer* pg_ = nullptr;
};

TEST_F(ReadOnlyArchive, ASelectOnlyRoleServesEveryReadAndRefusesWritesNamingTheFlag) {
  auto rec = leap::LoadLeapJson(LeapFile("wave.json"));
  ASSERT_TRUE(rec.ok());
  const auto stored = NewSession();
  ASSERT_TRUE(Stream(stored.id(), *rec, 2.0).ok());
  const auto ended = EndSession(stored.id());
  ASSERT_GT(ended.frame_count(), 10);
  const auto live = NewSession();  // stays live on the read-write server throughout
  const Served primary = Serve(channel_, stored.id());
  const std::string reader_url = SelectOnlyRole();

  // Without --read-only the role cannot open it: opening migrates and marks live sessions.
  {
    auto db = storage::Database::Open(reader_url);
    ASSERT_FALSE(db.ok());
    EXPECT_THAT(db.status().message(), HasSubstr("permission denied"));
    EXPECT_THAT(db.status().message(), ::testing::Not(HasSubstr("reader-pw")));
  }
  const int64_t audit_before = AuditRows();
  ASSERT_GT(audit_before, 0) << "the read-write server audits create, end, exports";

  rpc::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.db_path = reader_url;
  config.storage.read_only = true;
  auto replica = rpc::CaptureServer::Start(config);
  ASSERT_TRUE(replica.ok()) << replica.status().ToString();
  EXPECT_EQ((*replica)->db().interrupted_on_open(), 0);
  auto channel = grpc::CreateChannel((*replica)->address(), grpc::InsecureChannelCredentials());
  auto sessions = democap::v1::SessionService::NewStub(channel);
  auto archive = democap::v1::ArchiveService::NewStub(channel);

  const Served replicated = Serve(channel, stored.id());
  EXPECT_EQ(replicated.session, primary.session);
  EXPECT_EQ(replicated.frames, primary.frames);
  EXPECT_EQ(replicated.csv, primary.csv);
  EXPECT_EQ(replicated.events, primary.events);
  EXPECT_EQ(std::count(replicated.csv.begin(), replicated.csv.end(), '\n'),
            ended.frame_count() + 1);
  {
    democap::v1::ListSessionsRequest req;
    democap::v1::ListSessionsResponse resp;
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions->ListSessions(&ctx, req, &resp).ok());
    ASSERT_EQ(resp.sessions_size(), 2);
    EXPECT_EQ(resp.sessions(0).id(), live.id());
    EXPECT_EQ(resp.sessions(0).status(), democap::v1::SESSION_STATUS_LIVE)
        << "a read-only open marks nothing interrupted";
    EXPECT_EQ(resp.sessions(1).id(), stored.id());
  }

  const auto refused = [](const grpc::Status& st, const char* what) {
    EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << what;
    EXPECT_THAT(st.error_message(), HasSubstr("--read-only")) << what;
    EXPECT_THAT(st.error_message(), ::testing::Not(HasSubstr("reader-pw"))) << what;
  };
  {
    democap::v1::CreateSessionRequest req;
    democap::v1::Session s;
    grpc::ClientContext ctx;
    refused(sessions->CreateSession(&ctx, req, &s), "CreateSession");
  }
  {
    democap::v1::ResimulateRequest req;
    req.set_session_id(stored.id());
    democap::v1::ResimulateResponse out;
    grpc::ClientContext ctx;
    refused(archive->Resimulate(&ctx, req, &out), "Resimulate");
  }
  {
    democap::v1::DeleteSessionRequest req;
    req.set_id(stored.id());
    democap::v1::DeleteSessionResponse out;
    grpc::ClientContext ctx;
    refused(sessions->DeleteSession(&ctx, req, &out), "DeleteSession");
  }
  (*replica)->Shutdown();
  replica->reset();

  // Nothing was written: no audit row for the replica's reads, the live session still live, and
  // the read-write server goes on (it ends the live session and stores it).
  EXPECT_EQ(AuditRows(), audit_before);
  EXPECT_EQ(EndSession(live.id()).status(), democap::v1::SESSION_STATUS_ENDED);
  EXPECT_EQ(Serve(channel_, stored.id()).frames, primary.frames);
}

TEST_F(ReadOnlyArchive, ASchemaItCannotUseOrAnSqliteFileIsRefusedAtStart) {
  // An empty database (no democap schema) opened read-only: refused, not migrated.
  const std::string empty = pg_->NewDatabase();
  auto db = storage::Database::Open(empty, {.read_only = true});
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), Code::kFailedPrecondition);
  EXPECT_THAT(db.status().message(), HasSubstr("no democap schema"));
  EXPECT_THAT(Exec(empty, "SELECT 1 FROM schema_version"),
              HasSubstr("relation \"schema_version\" does not exist"));
  // A schema of another version: named.
  ASSERT_EQ(Exec(db_url_, "UPDATE schema_version SET version = version + 1"), "");
  db = storage::Database::Open(db_url_, {.read_only = true});
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), Code::kFailedPrecondition);
  EXPECT_THAT(db.status().message(), HasSubstr("schema version 3, this build's is 2"));
  ASSERT_EQ(Exec(db_url_, "UPDATE schema_version SET version = version - 1"), "");
  // SQLite: no read-only open.
  db = storage::Database::Open((dir_ / "x.db").string(), {.read_only = true});
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), Code::kInvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "x.db"));
  // democap-server: usage errors, exit 2.
  const std::string bin = std::string(DEMOCAP_BINARY_DIR) + "/server/rpc/democap-server";
  for (const std::string& args : {"--read-only --db " + (dir_ / "y.db").string(),
                                  "--read-only --db " + db_url_ + " --archive " + db_url_}) {
    const int status =
        std::system((bin + " " + args + " --listen 127.0.0.1:0 2>/dev/null").c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << args;
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ / "y.db"));
}

}  // namespace
}  // namespace democap::e2e
