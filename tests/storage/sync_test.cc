// Stations sync to an archive (issue 18 item 3, storage/sync.h): a station's SQLite file, open
// by its Database as under a running server, pushed to a real PostgreSQL (tests/pg/pg_server.h).
// Which sessions go, that every record arrives exactly, that pushing twice stores once, that a
// cut push leaves nothing and the next completes it, that a mismatch is refused, that an
// archive down is an error naming host and cause, and that the background syncer catches up.
#include <libpq-fe.h>
#include <sqlite3.h>

#include <chrono>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/database.h"
#include "storage/sync.h"
#include "tests/pg/pg_server.h"
#include "tests/storage/test_util.h"

namespace democap::storage {
namespace {

using testing::Blob;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::QueryText;

constexpr int64_t kTickUs = 20'000;

// The first column of the first row of `sql` on the archive, as text ("" without a row).
std::string PgText(const std::string& url, const std::string& sql) {
  PGconn* conn = PQconnectdb(url.c_str());
  std::string out;
  if (PQstatus(conn) != CONNECTION_OK) {
    ADD_FAILURE() << PQerrorMessage(conn);
  } else {
    PGresult* r = PQexec(conn, sql.c_str());
    const auto st = PQresultStatus(r);
    if (st != PGRES_TUPLES_OK && st != PGRES_COMMAND_OK)
      ADD_FAILURE() << sql << ": " << PQerrorMessage(conn);
    if (st == PGRES_TUPLES_OK && PQntuples(r) > 0) out = PQgetvalue(r, 0, 0);
    PQclear(r);
  }
  PQfinish(conn);
  return out;
}

void Exec(const std::string& file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  sqlite3_busy_timeout(db, 5000);
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);
}

struct Rows {
  std::vector<FrameRecord> frames;
  std::vector<InputRecord> inputs;
  std::vector<EventRecord> events;
};

Rows Read(Database& db, int64_t id) {
  Rows r;
  EXPECT_TRUE(db.ReadFrames(id, 0, -1, [&](const FrameRecord& f) {
                  r.frames.push_back(f);
                  return true;
                }).ok());
  EXPECT_TRUE(db.ReadInputs(id, 0, -1, [&](const InputRecord& i) {
                  r.inputs.push_back(i);
                  return true;
                }).ok());
  EXPECT_TRUE(db.ReadEvents(id, {}, [&](const EventRecord& e) {
                  r.events.push_back(e);
                  return true;
                }).ok());
  return r;
}

// Equal but for session ids.
void ExpectSameRows(const Rows& a, const Rows& b) {
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(a.frames[i].tick, b.frames[i].tick);
    EXPECT_EQ(a.frames[i].time_us, b.frames[i].time_us);
    EXPECT_EQ(a.frames[i].data, b.frames[i].data) << "frame " << i;
  }
  ASSERT_EQ(a.inputs.size(), b.inputs.size());
  for (size_t i = 0; i < a.inputs.size(); ++i) {
    const auto &x = a.inputs[i], &y = b.inputs[i];
    EXPECT_EQ(std::tie(x.tick, x.sequence, x.side, x.applied, x.received_us, x.data),
              std::tie(y.tick, y.sequence, y.side, y.applied, y.received_us, y.data));
  }
  ASSERT_EQ(a.events.size(), b.events.size());
  for (size_t i = 0; i < a.events.size(); ++i) {
    const auto &x = a.events[i], &y = b.events[i];
    EXPECT_EQ(std::tie(x.tick, x.kind, x.data, x.time_us, x.mate),
              std::tie(y.tick, y.kind, y.data, y.time_us, y.mate));
  }
}

class SyncTest : public ::testing::Test {
 protected:
  void SetUp() override {
    station_ = dir_.File("station.db");
    std::string why;
    url_ = democap::testing::NewPgDatabase(&why);
    if (url_.empty() && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_FALSE(url_.empty()) << why;
    auto db = Database::Open(station_);
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    db_ = std::move(db).value();
  }

  // A session of `frames` frames (random sizes, NULs), inputs and events, left live or
  // finished with `status`.
  int64_t Capture(int64_t frames, std::optional<SessionStatus> status,
                  const std::string& resimulated_from = "") {
    auto id = db_->CreateSession({.assembly = "airplane",
                                  .name = "demo \xc3\xa9",
                                  .operator_name = "ann",
                                  .created_us = 1'700'000'000'000'000 + frames,
                                  .settings = std::string("set\0tings", 9),
                                  .resimulated_from = resimulated_from,
                                  .assembly_hash = "h1",
                                  .server_version = "0.9",
                                  .mates_total = 3});
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    std::mt19937_64 rng(static_cast<uint64_t>(*id) * 7919);
    for (int64_t t = 0; t < frames; ++t) {
      const uint64_t seed = rng(), size = rng() % 3000;  // in this order: seeded, repeatable
      EXPECT_TRUE(db_->EnqueueFrame({*id, t, t * kTickUs, Blob(seed, size)}));
      if (t % 3 == 0) {
        EXPECT_TRUE(db_->EnqueueInput({*id, t, (1ull << 63) + static_cast<uint64_t>(t),
                                       static_cast<int32_t>(t % 2), t % 6 == 0, t * 7,
                                       Blob(seed + 1, 100)}));
      }
      if (t % 40 == 5) {
        EXPECT_TRUE(db_->EnqueueEvent(
            {*id, t, kAssembledKind, Blob(seed + 2, 30), t * 11, "m" + std::to_string(t % 3)}));
      }
    }
    if (status) {
      EXPECT_TRUE(db_->FinishSession(*id, *status, 1'800'000'000'000'000, "stats").ok());
    }
    EXPECT_TRUE(db_->Flush().ok());
    return *id;
  }

  Result<SyncReport> Sync(SyncOptions options = {}) {
    if (options.station.empty()) options.station = "lab-1";
    return SyncToArchive(station_, url_, options);
  }
  std::vector<int64_t> StationIds(const SyncReport& r) {
    std::vector<int64_t> ids;
    for (const auto& s : r.sessions) ids.push_back(s.station_id);
    return ids;
  }
  std::string ArchivedUs(int64_t id) {
    return QueryText(station_, "SELECT archived_us FROM sessions WHERE id = " + std::to_string(id));
  }
  std::unique_ptr<Database> Archive() {
    auto db = Database::Open(url_);
    EXPECT_TRUE(db.ok()) << db.status().ToString();
    return db.ok() ? std::move(db).value() : nullptr;
  }

  testing::TempDir dir_;
  std::string station_, url_;
  std::unique_ptr<Database> db_;
};

TEST_F(SyncTest, PushesFinishedSessionsOnceWithEveryRecord) {
  const int64_t ended = Capture(300, SessionStatus::kEnded);
  const int64_t interrupted = Capture(50, SessionStatus::kInterrupted);
  const int64_t live = Capture(20, std::nullopt);
  const int64_t deleted = Capture(10, SessionStatus::kEnded);
  ASSERT_TRUE(db_->DeleteSession(deleted, 5).ok());
  const int64_t failed = Capture(5, SessionStatus::kFailed);
  const int64_t resim = Capture(30, SessionStatus::kEnded, std::to_string(ended));

  auto first = Sync();
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ(StationIds(*first), (std::vector<int64_t>{ended, interrupted, resim}));
  EXPECT_EQ(first->frames, 380);
  for (int64_t id : {ended, interrupted, resim}) EXPECT_NE(ArchivedUs(id), "0") << id;
  for (int64_t id : {live, deleted, failed}) EXPECT_EQ(ArchivedUs(id), "0") << id;

  auto archive = Archive();
  ASSERT_TRUE(archive);
  auto listed = archive->ListSessions({.limit = 100});
  ASSERT_TRUE(listed.ok());
  ASSERT_EQ(listed->size(), 3u);
  for (const auto& synced : first->sessions) {
    auto a = archive->GetSession(synced.archive_id);
    auto s = db_->GetSession(synced.station_id);
    ASSERT_TRUE(a.ok() && s.ok());
    EXPECT_EQ(a->station, "lab-1");
    EXPECT_EQ(a->station_session_id, s->id);
    EXPECT_EQ(std::tie(a->assembly, a->name, a->operator_name, a->status, a->created_us,
                       a->ended_us, a->frame_count, a->last_tick, a->settings, a->stats),
              std::tie(s->assembly, s->name, s->operator_name, s->status, s->created_us,
                       s->ended_us, s->frame_count, s->last_tick, s->settings, s->stats));
    EXPECT_EQ(std::tie(a->assembly_hash, a->server_version, a->mates_total, a->mates_assembled),
              std::tie(s->assembly_hash, s->server_version, s->mates_total, s->mates_assembled));
    const Rows station_rows = Read(*db_, synced.station_id);
    ExpectSameRows(station_rows, Read(*archive, synced.archive_id));
    FrameDigest digest;
    for (const auto& f : station_rows.frames) digest.Add(f);
    EXPECT_EQ(synced.digest, digest.value());
    EXPECT_EQ(synced.inputs, static_cast<int64_t>(station_rows.inputs.size()));
  }
  // The resimulation names its source by the archive's id.
  auto resim_archived = archive->GetSession(first->sessions[2].archive_id);
  ASSERT_TRUE(resim_archived.ok());
  EXPECT_EQ(resim_archived->resimulated_from, std::to_string(first->sessions[0].archive_id));

  // Twice: nothing more.
  auto second = Sync();
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_TRUE(second->sessions.empty());
  // Committed but not marked (a crash between the archive's COMMIT and the mark): verified and
  // marked, not stored again.
  Exec(station_, "UPDATE sessions SET archived_us = 0 WHERE id = " + std::to_string(ended));
  auto third = Sync();
  ASSERT_TRUE(third.ok()) << third.status().ToString();
  ASSERT_EQ(StationIds(*third), std::vector<int64_t>{ended});
  EXPECT_TRUE(third->sessions[0].found);
  EXPECT_EQ(third->sessions[0].archive_id, first->sessions[0].archive_id);
  EXPECT_EQ(third->sessions[0].digest, first->sessions[0].digest);
  EXPECT_NE(ArchivedUs(ended), "0");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM sessions"), "3");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM frames"), "380");

  // The live one, once finished; the station filter of the archive's list.
  ASSERT_TRUE(db_->FinishSession(live, SessionStatus::kEnded, 9, "").ok());
  auto fourth = Sync();
  ASSERT_TRUE(fourth.ok()) << fourth.status().ToString();
  EXPECT_EQ(StationIds(*fourth), std::vector<int64_t>{live});
  auto lab1 = archive->ListSessions({.station = "lab-1", .limit = 100});
  auto other = archive->ListSessions({.station = "lab-2", .limit = 100});
  ASSERT_TRUE(lab1.ok() && other.ok());
  EXPECT_EQ(lab1->size(), 4u);
  EXPECT_TRUE(other->empty());
  auto on_station = db_->ListSessions({.station = "lab-1", .limit = 100});
  ASSERT_TRUE(on_station.ok());
  EXPECT_TRUE(on_station->empty()) << "a station's own file has no synced sessions";
}

TEST_F(SyncTest, ACutPushRollsBackWholeAndTheNextCompletesIt) {
  const int64_t id = Capture(2000, SessionStatus::kEnded);
  int64_t sent_when_cut = 0;
  auto cut = Sync({.on_frames =
                       [&](int64_t, int64_t sent) {
                         sent_when_cut = sent;
                         return sent < 500;
                       },
                   .part_bytes = 64 << 10});
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.status().code(), Code::kUnavailable);
  EXPECT_THAT(cut.status().message(), HasSubstr("abandoned"));
  EXPECT_GE(sent_when_cut, 500);
  EXPECT_LT(sent_when_cut, 2000);
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM sessions"), "0");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM frames"), "0");
  EXPECT_EQ(ArchivedUs(id), "0");

  auto again = Sync();
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  ASSERT_EQ(StationIds(*again), std::vector<int64_t>{id});
  EXPECT_FALSE(again->sessions[0].found);
  EXPECT_EQ(again->sessions[0].frames, 2000);
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM sessions"), "1");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM frames"), "2000");
  auto archive = Archive();
  ASSERT_TRUE(archive);
  ExpectSameRows(Read(*db_, id), Read(*archive, again->sessions[0].archive_id));
}

TEST_F(SyncTest, AMismatchIsRefusedAndLeavesTheSessionUnmarked) {
  const int64_t id = Capture(100, SessionStatus::kEnded);
  auto first = Sync();
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  const std::string archive_id = std::to_string(first->sessions.at(0).archive_id);
  PgText(url_,
         "UPDATE frames SET data = '\\x00'::bytea WHERE session = " + archive_id + " AND tick = 7");
  Exec(station_, "UPDATE sessions SET archived_us = 0 WHERE id = " + std::to_string(id));
  auto second = Sync();
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), Code::kFailedPrecondition);
  EXPECT_THAT(second.status().message(), HasSubstr("session " + std::to_string(id)));
  EXPECT_THAT(second.status().message(), HasSubstr("verification failed"));
  EXPECT_EQ(ArchivedUs(id), "0");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM sessions"), "1");
}

TEST_F(SyncTest, AnArchiveDownOrRefusingIsAnErrorNamingHostAndCause) {
  const int64_t id = Capture(10, SessionStatus::kEnded);
  auto refused = SyncToArchive(station_, "postgresql://democap:s3cret@127.0.0.1:1/archive",
                               {.station = "lab-1"});
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Code::kUnavailable);
  EXPECT_THAT(refused.status().message(), HasSubstr("127.0.0.1"));
  EXPECT_THAT(refused.status().message(), HasSubstr("Connection refused"));
  EXPECT_THAT(refused.status().message(), Not(HasSubstr("s3cret")));
  std::string wrong = url_;
  wrong.replace(wrong.find(":democap-test@"), 14, ":wrong@");
  auto password = SyncToArchive(station_, wrong, {.station = "lab-1"});
  ASSERT_FALSE(password.ok());
  EXPECT_THAT(password.status().message(), HasSubstr("password authentication failed"));
  EXPECT_EQ(ArchivedUs(id), "0");

  for (const std::string& station : {std::string(), std::string("bad\xff")}) {
    auto bad = SyncToArchive(station_, url_, {.station = station});
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.status().code(), Code::kInvalidArgument);
    EXPECT_THAT(bad.status().message(), HasSubstr("station"));
  }
  auto not_pg = SyncToArchive(station_, dir_.File("other.db"), {.station = "lab-1"});
  EXPECT_EQ(not_pg.status().code(), Code::kInvalidArgument);
  auto missing = SyncToArchive(dir_.File("none.db"), url_, {.station = "lab-1"});
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("none.db"));
  // Every attempt failed before touching the archive: not even its schema is there.
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM pg_tables WHERE tablename = 'sessions'"), "0");
}

TEST_F(SyncTest, TheBackgroundSyncerRetriesWhileTheArchiveIsDownAndCatchesUp) {
  std::string why;
  auto* server = democap::testing::PgServer::Shared(&why);
  ASSERT_NE(server, nullptr) << why;
  const int64_t first = Capture(40, SessionStatus::kEnded);
  ASSERT_TRUE(server->Stop());
  ArchiveSyncer syncer(station_, url_, {.station = "lab-1"}, /*interval_ms=*/50);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (syncer.stats().failed_rounds < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto down = syncer.stats();
  EXPECT_GE(down.failed_rounds, 1);
  EXPECT_THAT(down.last_error, HasSubstr("127.0.0.1"));
  EXPECT_EQ(down.sessions, 0);
  // The station keeps capturing meanwhile.
  const int64_t second = Capture(25, SessionStatus::kInterrupted);
  EXPECT_EQ(ArchivedUs(first), "0");
  ASSERT_TRUE(server->Resume());
  while (syncer.stats().sessions < 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto up = syncer.stats();
  EXPECT_EQ(up.sessions, 2);
  EXPECT_EQ(up.frames, 65);
  EXPECT_EQ(up.last_error, "");
  EXPECT_NE(ArchivedUs(first), "0");
  EXPECT_NE(ArchivedUs(second), "0");
  EXPECT_EQ(PgText(url_, "SELECT count(*) FROM frames"), "65");
}

}  // namespace
}  // namespace democap::storage
