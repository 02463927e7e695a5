// Queries over the archive (issue 16): the columns the writer maintains (mates_assembled from
// the ASSEMBLED events it stores), the session filters on them, and events across sessions.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sqlite3.h>

#include "storage/database.h"
#include "tests/storage/test_util.h"

namespace democap::storage {
namespace {

using ::testing::ElementsAre;
using testing::TempDir;

constexpr int32_t kRefused = 14;  // democap.v1.EVENT_KIND_REFUSED
constexpr int32_t kGrasp = 7;

class QueryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto db = Database::Open(path_);
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    db_ = std::move(db).value();
  }

  int64_t Create(const std::string& assembly, const std::string& hash, int64_t mates_total) {
    auto id = db_->CreateSession(NewSession{.assembly = assembly,
                                            .created_us = 1,
                                            .assembly_hash = hash,
                                            .server_version = "9.8.7",
                                            .mates_total = mates_total});
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    return id.ok() ? *id : -1;
  }
  void Event(int64_t session, int64_t tick, int32_t kind, const std::string& mate = "") {
    ASSERT_TRUE(db_->EnqueueEvent(EventRecord{.session_id = session,
                                              .tick = tick,
                                              .kind = kind,
                                              .data = "e" + std::to_string(tick),
                                              .time_us = 1'000'000 + tick * 20'000,
                                              .mate = mate}));
  }
  void Frames(int64_t session, int64_t n) {
    for (int64_t t = 0; t < n; ++t) ASSERT_TRUE(db_->EnqueueFrame({session, t, t * 20'000, "f"}));
  }
  std::vector<int64_t> List(SessionFilter filter) {
    auto rows = db_->ListSessions(filter);
    EXPECT_TRUE(rows.ok()) << rows.status().ToString();
    std::vector<int64_t> ids;
    if (rows.ok())
      for (const auto& r : *rows) ids.push_back(r.id);
    return ids;
  }
  std::vector<std::pair<int64_t, int64_t>> Query(const EventQuery& q) {  // (session, tick)
    std::vector<std::pair<int64_t, int64_t>> out;
    Status st = db_->QueryEvents(q, [&](const QueriedEvent& e) {
      out.emplace_back(e.event.session_id, e.event.tick);
      EXPECT_EQ(e.event.data, "e" + std::to_string(e.event.tick));
      EXPECT_EQ(e.event.time_us, 1'000'000 + e.event.tick * 20'000);
      last_id_ = e.id;
      return true;
    });
    EXPECT_TRUE(st.ok()) << st.ToString();
    return out;
  }

  TempDir dir_;
  const std::string path_ = dir_.File("q.db");
  std::unique_ptr<Database> db_;
  int64_t last_id_ = 0;
};

TEST_F(QueryTest, WriterCountsDistinctAssembledMatesAndListFiltersOnThem) {
  const int64_t complete = Create("airplane", "aaaa", 2);
  const int64_t half = Create("airplane", "aaaa", 2);
  const int64_t other_hash = Create("airplane", "bbbb", 2);
  const int64_t no_mates = Create("hands-only", "", 0);
  Event(complete, 10, kAssembledKind, "m1");
  Event(complete, 11, kAssembledKind, "m1");  // the same mate again: still one
  Event(complete, 20, kGrasp);
  Frames(complete, 30);
  ASSERT_TRUE(db_->Flush().ok());
  Event(complete, 40, kAssembledKind, "m2");  // a later batch
  Event(half, 12, kAssembledKind, "m1");
  Frames(half, 10);
  Frames(no_mates, 5);
  ASSERT_TRUE(db_->Flush().ok());

  auto rec = db_->GetSession(complete);
  ASSERT_TRUE(rec.ok());
  EXPECT_EQ(rec->mates_assembled, 2);
  EXPECT_EQ(rec->mates_total, 2);
  EXPECT_EQ(rec->assembly_hash, "aaaa");
  EXPECT_EQ(rec->server_version, "9.8.7");
  EXPECT_EQ(db_->GetSession(half)->mates_assembled, 1);
  EXPECT_EQ(db_->GetSession(other_hash)->mates_assembled, 0);

  // A session without mates is never complete (nothing was assembled).
  EXPECT_THAT(List({.complete = true}), ElementsAre(complete));
  EXPECT_THAT(List({.min_mates_assembled = 1}), ElementsAre(half, complete));
  EXPECT_THAT(List({.assembly_hash = "aaaa"}), ElementsAre(half, complete));
  EXPECT_THAT(List({.assembly_hash = "bbbb"}), ElementsAre(other_hash));
  EXPECT_THAT(List({.min_frames = 10}), ElementsAre(half, complete));
  EXPECT_THAT(List({.min_frames = 1, .max_frames = 10}), ElementsAre(no_mates, half));
  EXPECT_THAT(List({.assembly_hash = "aaaa", .min_frames = 11}), ElementsAre(complete));
}

TEST_F(QueryTest, EventsAcrossSessionsByKindAssemblyTimeAndPage) {
  const int64_t a = Create("airplane", "h", 4);
  const int64_t b = Create("cube", "h", 1);
  const int64_t c = Create("airplane", "h", 4);
  Event(a, 1, kRefused);
  Event(b, 2, kRefused);
  Event(a, 3, kGrasp);
  Event(c, 4, kRefused);
  Event(c, 5, kAssembledKind, "m");
  ASSERT_TRUE(db_->Flush().ok());

  EXPECT_THAT(Query({.kinds = {kRefused}}),
              ElementsAre(std::pair{a, 1}, std::pair{b, 2}, std::pair{c, 4}));
  EXPECT_THAT(Query({.kinds = {kRefused}, .assembly = "airplane"}),
              ElementsAre(std::pair{a, 1}, std::pair{c, 4}));
  EXPECT_THAT(Query({.kinds = {kRefused, kGrasp}, .assembly = "airplane"}),
              ElementsAre(std::pair{a, 1}, std::pair{a, 3}, std::pair{c, 4}));
  EXPECT_EQ(Query({}).size(), 5u);  // every kind
  // Strict bounds: tick 2 is at 1.04 s, tick 5 at 1.1 s.
  EXPECT_THAT(Query({.after_us = 1'040'000, .before_us = 1'100'001}),
              ElementsAre(std::pair{a, 3}, std::pair{c, 4}, std::pair{c, 5}));
  EXPECT_TRUE(Query({.assembly = "nothing"}).empty());

  // Pages of two, each after the last id of the one before, cover the five once.
  std::vector<std::pair<int64_t, int64_t>> all;
  int64_t after = 0;
  for (int page = 0; page < 4; ++page) {
    const auto got = Query({.limit = 2, .after_id = after});
    if (got.empty()) break;
    EXPECT_LE(got.size(), 2u);
    all.insert(all.end(), got.begin(), got.end());
    after = last_id_;
  }
  EXPECT_THAT(all, ElementsAre(std::pair{a, 1}, std::pair{b, 2}, std::pair{a, 3}, std::pair{c, 4},
                               std::pair{c, 5}));
  EXPECT_EQ(db_->QueryEvents({.limit = 0}, [](const QueriedEvent&) { return true; }).code(),
            Code::kInvalidArgument);
}

TEST_F(QueryTest, TheQueriesWalkIndexes) {
  // The shapes of Database's statements (database.cc kQueryEvents, writer.cc kUpdateMates).
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  auto explain = [&](const char* sql) {
    sqlite3_stmt* stmt = nullptr;
    std::string details;
    EXPECT_EQ(sqlite3_prepare_v2(raw, sql, -1, &stmt, nullptr), SQLITE_OK) << sqlite3_errmsg(raw);
    while (stmt && sqlite3_step(stmt) == SQLITE_ROW)
      details += std::string(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 3))) + "\n";
    sqlite3_finalize(stmt);
    return details;
  };
  EXPECT_THAT(explain("EXPLAIN QUERY PLAN SELECT e.id, e.data FROM events e WHERE e.kind IN "
                      "(SELECT value FROM json_each('[14]')) AND e.time_us > 0 AND e.time_us < 9 "
                      "ORDER BY e.id LIMIT 5"),
              ::testing::HasSubstr("SEARCH e USING INDEX events_kind_time (kind=? AND time_us>?"));
  EXPECT_THAT(explain("EXPLAIN QUERY PLAN SELECT count(DISTINCT mate) FROM events WHERE "
                      "session = 1 AND kind = 9 AND mate != ''"),
              ::testing::HasSubstr("USING COVERING INDEX events_session_kind"));
  sqlite3_close(raw);
}

}  // namespace
}  // namespace democap::storage
