// The storage behaviour both backends share (issue 18 item 2), run against SQLite and against a
// real PostgreSQL that tests/pg/pg_server.h starts: sessions, frames, inputs, events, the
// writer's batching and refusals, the queries, audit and delete, reopening after a stop. The
// SQLite-only facts (pages, WAL, file sizes, full disk) stay in database_test.cc and the others.
#include <algorithm>
#include <chrono>
#include <limits>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/database.h"
#include "tests/pg/pg_server.h"
#include "tests/storage/test_util.h"

namespace democap::storage {
namespace {

using testing::Blob;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr int64_t kTickUs = 20'000;
constexpr DatabaseOptions kManualCommit{.batch_interval_ms = 600'000};

class BackendTest : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (std::string(GetParam()) == "sqlite") {
      path_ = dir_.File("b.db");
      return;
    }
    std::string why;
    path_ = democap::testing::NewPgDatabase(&why);
    if (path_.empty() && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_FALSE(path_.empty()) << why;
  }

  std::unique_ptr<Database> Open(const DatabaseOptions& options = {}) {
    auto db = Database::Open(path_, options);
    EXPECT_TRUE(db.ok()) << db.status().ToString();
    return db.ok() ? std::move(db).value() : nullptr;
  }

  static int64_t NewLive(Database& db, const std::string& assembly = "airplane",
                         const std::string& op = "ann", int64_t created_us = 1) {
    auto id = db.CreateSession(
        {.assembly = assembly, .name = "demo", .operator_name = op, .created_us = created_us});
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    return id.ok() ? *id : -1;
  }
  static FrameRecord Frame(int64_t session, int64_t tick, size_t size = 2048) {
    return FrameRecord{session, tick, tick * kTickUs, Blob(session * 1'000'003 + tick, size)};
  }
  static std::vector<FrameRecord> Frames(Database& db, int64_t session, int64_t from = 0,
                                         int64_t to = -1) {
    std::vector<FrameRecord> out;
    Status st = db.ReadFrames(session, from, to, [&](const FrameRecord& f) {
      out.push_back(f);
      return true;
    });
    EXPECT_TRUE(st.ok()) << st.ToString();
    return out;
  }
  static std::vector<int64_t> Ticks(const std::vector<FrameRecord>& frames) {
    std::vector<int64_t> t;
    for (const auto& f : frames) t.push_back(f.tick);
    return t;
  }
  static std::vector<int64_t> Range(int64_t from, int64_t to) {
    std::vector<int64_t> v;
    for (int64_t i = from; i < to; ++i) v.push_back(i);
    return v;
  }
  std::vector<int64_t> List(Database& db, SessionFilter filter) {
    auto got = db.ListSessions(filter);
    EXPECT_TRUE(got.ok()) << got.status().ToString();
    std::vector<int64_t> ids;
    if (got.ok()) {
      for (const auto& s : *got) ids.push_back(s.id);
    }
    return ids;
  }

  testing::TempDir dir_;
  std::string path_;
};

TEST_P(BackendTest, SessionRoundTripAndFinish) {
  auto db = Open();
  const NewSession in{.assembly = "airplane",
                      .name = "Zürich run 3",
                      .operator_name = "ann",
                      .created_us = 1'700'000'000'123'456,
                      .settings = std::string("\0\x01settings\xff", 12),
                      .resimulated_from = "17",
                      .robot_run_of = "4",
                      .workcell = "cell",
                      .assembly_hash = "abc",
                      .server_version = "1.2.3",
                      .mates_total = 6};
  auto id = db->CreateSession(in);
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  auto s = db->GetSession(*id);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->name, in.name);
  EXPECT_EQ(s->status, SessionStatus::kLive);
  EXPECT_EQ(s->created_us, in.created_us);
  EXPECT_EQ(s->settings, in.settings);  // a NUL and 0xff survive
  EXPECT_EQ(s->last_tick, -1);
  EXPECT_EQ(s->robot_run_of, "4");
  EXPECT_EQ(s->workcell, "cell");
  EXPECT_EQ(s->assembly_hash, "abc");
  EXPECT_EQ(s->server_version, "1.2.3");
  EXPECT_EQ(s->mates_total, 6);
  const std::string stats("\x08\x00\x10\x05", 4);
  ASSERT_TRUE(db->FinishSession(*id, SessionStatus::kEnded, in.created_us + 5, stats).ok());
  s = db->GetSession(*id);
  EXPECT_EQ(s->status, SessionStatus::kEnded);
  EXPECT_EQ(s->ended_us, in.created_us + 5);
  EXPECT_EQ(s->stats, stats);
  EXPECT_EQ(db->FinishSession(*id + 1, SessionStatus::kEnded, 0, "").code(), Code::kNotFound);
  EXPECT_EQ(db->FinishSession(*id, SessionStatus::kLive, 0, "").code(), Code::kInvalidArgument);
  EXPECT_EQ(db->GetSession(*id + 1).status().code(), Code::kNotFound);
  EXPECT_GT(NewLive(*db), *id);
}

TEST_P(BackendTest, FramesRoundTripInTickOrderWithExactBytes) {
  auto db = Open();
  const int64_t a = NewLive(*db), b = NewLive(*db);
  std::mt19937 rng(7);
  std::vector<FrameRecord> expected;
  for (int t = 0; t < 500; ++t) {
    expected.push_back(Frame(a, t, t == 3 ? 0 : rng() % 5000));
    ASSERT_TRUE(db->EnqueueFrame(expected.back()));
    ASSERT_TRUE(db->EnqueueFrame(Frame(b, t, 100)));
  }
  ASSERT_TRUE(db->Flush().ok());
  const auto frames = Frames(*db, a);
  ASSERT_EQ(frames.size(), expected.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].tick, expected[i].tick);
    EXPECT_EQ(frames[i].time_us, expected[i].time_us);
    ASSERT_EQ(frames[i].data, expected[i].data) << "tick " << i;
  }
  EXPECT_EQ(db->GetSession(a)->frame_count, 500);
  EXPECT_EQ(db->GetSession(a)->last_tick, 499);
  EXPECT_EQ(db->GetSession(b)->frame_count, 500);
  EXPECT_EQ(Ticks(Frames(*db, a, 100, 199)), Range(100, 200));
  std::vector<int64_t> by_time;
  ASSERT_TRUE(db->ReadFramesByTime(a, 10 * kTickUs, 20 * kTickUs, [&](const FrameRecord& f) {
                  by_time.push_back(f.tick);
                  return true;
                }).ok());
  EXPECT_EQ(by_time, Range(10, 21));
  // Stopping early, then reading again on the same (pooled) connections.
  for (int round = 0; round < 3; ++round) {
    int calls = 0;
    ASSERT_TRUE(db->ReadFrames(a, 0, -1, [&](const FrameRecord&) { return ++calls < 5; }).ok());
    EXPECT_EQ(calls, 5);
  }
  EXPECT_EQ(Frames(*db, b).size(), 500u);
  EXPECT_TRUE(Frames(*db, a, 600, 700).empty());
  EXPECT_EQ(db->ReadFrames(b + 1, 0, -1, [](const FrameRecord&) { return true; }).code(),
            Code::kNotFound);
}

TEST_P(BackendTest, InputsAndEventsRoundTripInOrder) {
  auto db = Open();
  const int64_t id = NewLive(*db);
  const std::vector<InputRecord> in = {
      {id, 0, std::numeric_limits<uint64_t>::max(), 1, false, 10, Blob(1, 300)},
      {id, 0, uint64_t{1} << 63, 2, true, 11, Blob(2, 0)},
      {id, 1, 7, 3, true, 12, Blob(3, 40)},
      {id, 2, 8, 1, true, 13, std::string("\0", 1)},
  };
  for (const auto& r : in) ASSERT_TRUE(db->EnqueueInput(r));
  const std::vector<std::pair<int64_t, int32_t>> events = {{5, 7}, {1, 1}, {5, 8}, {9, 7}, {3, 9}};
  for (size_t i = 0; i < events.size(); ++i)
    ASSERT_TRUE(db->EnqueueEvent({id, events[i].first, events[i].second, Blob(i, 50)}));
  ASSERT_TRUE(db->Flush().ok());
  std::vector<InputRecord> out;
  ASSERT_TRUE(db->ReadInputs(id, 0, -1, [&](const InputRecord& r) {
                  out.push_back(r);
                  return true;
                }).ok());
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(out[i].tick, in[i].tick);
    EXPECT_EQ(out[i].sequence, in[i].sequence) << i;
    EXPECT_EQ(out[i].side, in[i].side);
    EXPECT_EQ(out[i].applied, in[i].applied);
    EXPECT_EQ(out[i].received_us, in[i].received_us);
    EXPECT_EQ(out[i].data, in[i].data);
  }
  using P = std::pair<int64_t, int32_t>;
  auto read = [&](const std::vector<int32_t>& kinds) {
    std::vector<P> got;
    EXPECT_TRUE(db->ReadEvents(id, kinds, [&](const EventRecord& e) {
                    got.emplace_back(e.tick, e.kind);
                    const size_t i =
                        std::find(events.begin(), events.end(), got.back()) - events.begin();
                    EXPECT_EQ(e.data, Blob(i, 50));
                    return true;
                  }).ok());
    return got;
  };
  EXPECT_THAT(read({}), ElementsAre(P{1, 1}, P{3, 9}, P{5, 7}, P{5, 8}, P{9, 7}));
  EXPECT_THAT(read({9, 1}), ElementsAre(P{1, 1}, P{3, 9}));
  EXPECT_EQ(db->writer_stats().inputs_written, 4);
  EXPECT_EQ(db->writer_stats().events_written, 5);
}

TEST_P(BackendTest, ListSessionsFiltersAndPages) {
  auto db = Open();
  std::vector<int64_t> ids;
  for (int i = 0; i < 12; ++i) {
    ids.push_back(
        NewLive(*db, i % 2 ? "cassette" : "airplane", i % 3 ? "bob" : "ann", 1000 * (i + 1)));
    if (i % 4 == 1) {
      ASSERT_TRUE(db->FinishSession(ids.back(), SessionStatus::kEnded, 1, "").ok());
    }
  }
  EXPECT_THAT(List(*db, {.status = SessionStatus::kEnded}), ElementsAre(ids[9], ids[5], ids[1]));
  EXPECT_THAT(List(*db, {.assembly = "cassette", .operator_name = "ann"}),
              ElementsAre(ids[9], ids[3]));
  EXPECT_THAT(List(*db, {.created_after_us = 10'000}), ElementsAre(ids[11], ids[10]));
  EXPECT_THAT(List(*db, {.created_after_us = 2000, .created_before_us = 4001}),
              ElementsAre(ids[3], ids[2]));
  EXPECT_THAT(List(*db, {.limit = 2, .before_id = ids[5]}), ElementsAre(ids[4], ids[3]));
  EXPECT_EQ(db->ListSessions({.limit = 0}).status().code(), Code::kInvalidArgument);
}

TEST_P(BackendTest, OneBatchPerFlushAndSyncCallsCommitWhatPrecedes) {
  auto db = Open(kManualCommit);
  const int64_t id = NewLive(*db);
  for (int t = 0; t < 100; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
  ASSERT_TRUE(db->EnqueueEvent({id, 0, 1, "e"}));
  EXPECT_EQ(db->GetSession(id)->frame_count, 0);  // queued, not committed
  EXPECT_GT(db->writer_stats().queued_bytes, 100 * 2048);
  ASSERT_TRUE(db->Flush().ok());
  EXPECT_EQ(db->writer_stats().frames_written, 100);
  EXPECT_EQ(db->writer_stats().batches, 1);
  EXPECT_EQ(db->writer_stats().queued_bytes, 0);
  EXPECT_EQ(db->GetSession(id)->last_tick, 99);
  ASSERT_TRUE(db->EnqueueFrame(Frame(id, 100)));
  ASSERT_TRUE(db->FinishSession(id, SessionStatus::kEnded, 1, "").ok());
  EXPECT_EQ(db->GetSession(id)->frame_count, 101);
}

TEST_P(BackendTest, RefusedRowsAreDroppedAloneAndReportedOnce) {
  auto db = Open(kManualCommit);
  const int64_t id = NewLive(*db);
  for (int t = 0; t < 10; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
  ASSERT_TRUE(db->EnqueueFrame(FrameRecord{id, 5, 0, "duplicate tick"}));
  ASSERT_TRUE(db->EnqueueFrame(Frame(id + 100, 0)));                     // no such session
  ASSERT_TRUE(db->EnqueueEvent(EventRecord{id + 100, 0, 1, "orphan"}));  // no such session
  ASSERT_TRUE(db->EnqueueEvent(EventRecord{id, 3, 1, "kept"}));
  Status flushed = db->Flush();
  EXPECT_EQ(flushed.code(), Code::kInvalidArgument) << flushed.ToString();
  EXPECT_TRUE(db->Flush().ok());
  const WriterStats stats = db->writer_stats();
  EXPECT_EQ(stats.write_errors, 3);
  EXPECT_EQ(stats.records_dropped, 3);
  EXPECT_EQ(stats.frames_written, 10);
  EXPECT_EQ(stats.events_written, 1);
  const auto frames = Frames(*db, id);
  ASSERT_EQ(Ticks(frames), Range(0, 10));
  EXPECT_EQ(frames[5].data, Frame(id, 5).data);  // the first tick 5 stays
  EXPECT_EQ(db->GetSession(id)->frame_count, 10);
}

TEST_P(BackendTest, ReopenKeepsCommittedDataAndInterruptsLiveSessions) {
  int64_t live, ended;
  {
    auto db = Open(kManualCommit);
    live = NewLive(*db);
    ended = NewLive(*db);
    for (int t = 0; t < 50; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(live, t)));
    ASSERT_TRUE(db->FinishSession(ended, SessionStatus::kEnded, 1234, "s").ok());
    for (int t = 50; t < 60; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(live, t)));
  }  // the destructor commits the queue
  auto db = Open();
  EXPECT_EQ(db->interrupted_on_open(), 1);
  EXPECT_EQ(db->GetSession(live)->status, SessionStatus::kInterrupted);
  EXPECT_EQ(db->GetSession(live)->frame_count, 60);
  EXPECT_EQ(Ticks(Frames(*db, live)), Range(0, 60));
  EXPECT_EQ(db->GetSession(ended)->status, SessionStatus::kEnded);
  db.reset();
  EXPECT_EQ(Open()->interrupted_on_open(), 0);
}

TEST_P(BackendTest, MatesAssembledAndEventQueries) {
  auto db = Open();
  const int64_t a = db->CreateSession({.assembly = "airplane", .mates_total = 2}).value();
  const int64_t b = db->CreateSession({.assembly = "cube", .mates_total = 1}).value();
  ASSERT_TRUE(db->EnqueueEvent({a, 1, kAssembledKind, "x", 1'000'020, "m1"}));
  ASSERT_TRUE(db->EnqueueEvent({a, 2, kAssembledKind, "x", 1'000'040, "m1"}));
  ASSERT_TRUE(db->EnqueueEvent({b, 3, 4, "x", 1'000'060, ""}));
  ASSERT_TRUE(db->Flush().ok());
  ASSERT_TRUE(db->EnqueueEvent({a, 4, kAssembledKind, "x", 1'000'080, "m2"}));
  ASSERT_TRUE(db->Flush().ok());
  EXPECT_EQ(db->GetSession(a)->mates_assembled, 2);
  EXPECT_THAT(List(*db, {.complete = true}), ElementsAre(a));
  auto query = [&](EventQuery q) {
    std::vector<int64_t> ticks;
    EXPECT_TRUE(db->QueryEvents(q, [&](const QueriedEvent& e) {
                    ticks.push_back(e.event.tick);
                    return true;
                  }).ok());
    return ticks;
  };
  EXPECT_THAT(query({}), ElementsAre(1, 2, 3, 4));
  EXPECT_THAT(query({.kinds = {4}}), ElementsAre(3));
  EXPECT_THAT(query({.assembly = "airplane"}), ElementsAre(1, 2, 4));
  EXPECT_THAT(query({.after_us = 1'000'040}), ElementsAre(3, 4));
  EXPECT_THAT(query({.limit = 2}), ElementsAre(1, 2));
}

TEST_P(BackendTest, AuditAndDelete) {
  auto db = Open();
  for (int i = 1; i <= 3; ++i)
    ASSERT_TRUE(db->AddAudit({.principal = "p" + std::to_string(i), .session = i % 2}).ok());
  auto audit = db->ListAudit(1, 10);
  ASSERT_TRUE(audit.ok()) << audit.status().ToString();
  ASSERT_EQ(audit->size(), 2u);
  EXPECT_EQ((*audit)[0].principal, "p3");
  const int64_t keep = NewLive(*db), gone = NewLive(*db);
  for (int t = 0; t < 20; ++t) {
    ASSERT_TRUE(db->EnqueueFrame(Frame(keep, t)));
    ASSERT_TRUE(db->EnqueueFrame(Frame(gone, t)));
    ASSERT_TRUE(db->EnqueueInput({gone, t, 1, 1, true, 0, "i"}));
  }
  EXPECT_EQ(db->DeleteSession(gone, 9).status().code(), Code::kFailedPrecondition);  // live
  ASSERT_TRUE(db->FinishSession(gone, SessionStatus::kEnded, 1, "").ok());
  auto report = db->DeleteSession(gone, 9);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->frames, 20);
  EXPECT_EQ(report->inputs, 20);
  EXPECT_EQ(db->GetSession(gone)->frame_count, 0);
  EXPECT_EQ(db->GetSession(gone)->deleted_us, 9);
  EXPECT_EQ(db->GetSession(keep)->deleted_us, 0);
  // A deleted session is left out of lists unless asked for (Session.deleted).
  EXPECT_THAT(List(*db, {}), ElementsAre(keep));
  EXPECT_THAT(List(*db, {.include_deleted = true}), ElementsAre(gone, keep));
  EXPECT_TRUE(Frames(*db, gone).empty());
  EXPECT_EQ(Frames(*db, keep).size(), 20u);
  EXPECT_EQ(db->DeleteSession(gone, 9).status().code(), Code::kFailedPrecondition);
  EXPECT_EQ(db->DeleteSession(gone + 100, 9).status().code(), Code::kNotFound);
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendTest, ::testing::Values("sqlite", "postgres"),
                         [](const ::testing::TestParamInfo<const char*>& p) {
                           return std::string(p.param);
                         });

// PostgreSQL only: the server restarting under an open Database (every connection breaks)
// loses nothing enqueued afterwards; the writer and the readers reconnect by themselves.
TEST(PgRestart, WriterAndReadersReconnect) {
  std::string why;
  auto* server = democap::testing::PgServer::Shared(&why);
  if (!server && why.starts_with("SKIP")) GTEST_SKIP() << why;
  ASSERT_TRUE(server) << why;
  auto db = Database::Open(server->NewDatabase());
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  const int64_t id = (*db)->CreateSession({.assembly = "a"}).value();
  for (int t = 0; t < 10; ++t) ASSERT_TRUE((*db)->EnqueueFrame({id, t, t * kTickUs, Blob(t, 100)}));
  ASSERT_TRUE((*db)->Flush().ok());
  ASSERT_EQ((*db)->GetSession(id)->frame_count, 10);  // a pooled reader now
  ASSERT_TRUE(server->Restart());
  for (int t = 10; t < 20; ++t)
    ASSERT_TRUE((*db)->EnqueueFrame({id, t, t * kTickUs, Blob(t, 100)}));
  Status flushed = (*db)->Flush();
  EXPECT_TRUE(flushed.ok()) << flushed.ToString();
  auto s = (*db)->GetSession(id);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->frame_count, 20);
  EXPECT_EQ((*db)->writer_stats().records_dropped, 0);
}

// PostgreSQL only: a read-only open (an archive replica's server, DatabaseOptions::read_only)
// reads what a read-write one committed, writes nothing, marks nothing interrupted.
TEST(PgReadOnly, ReadsWhatIsCommittedRefusesEveryWriteAndMarksNothing) {
  std::string why;
  auto* server = democap::testing::PgServer::Shared(&why);
  if (!server && why.starts_with("SKIP")) GTEST_SKIP() << why;
  ASSERT_TRUE(server) << why;
  const std::string url = server->NewDatabase();
  auto rw = Database::Open(url);
  ASSERT_TRUE(rw.ok()) << rw.status().ToString();
  const int64_t id = (*rw)->CreateSession({.assembly = "a"}).value();
  for (int t = 0; t < 30; ++t) ASSERT_TRUE((*rw)->EnqueueFrame({id, t, t * kTickUs, Blob(t, 64)}));
  ASSERT_TRUE((*rw)->Flush().ok());  // the session stays live
  auto ro = Database::Open(url, {.read_only = true});
  ASSERT_TRUE(ro.ok()) << ro.status().ToString();
  EXPECT_TRUE((*ro)->read_only());
  EXPECT_FALSE((*rw)->read_only());
  EXPECT_EQ((*ro)->interrupted_on_open(), 0);
  auto s = (*ro)->GetSession(id);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->status, SessionStatus::kLive);
  EXPECT_EQ(s->frame_count, 30);
  int64_t frames = 0;
  ASSERT_TRUE((*ro)
                  ->ReadFrames(id, 0, -1,
                               [&](const FrameRecord& f) {
                                 EXPECT_EQ(f.data, Blob(f.tick, 64));
                                 return ++frames > 0;
                               })
                  .ok());
  EXPECT_EQ(frames, 30);
  const auto refused = [](const Status& st, const char* what) {
    EXPECT_EQ(st.code(), Code::kFailedPrecondition) << what;
    EXPECT_THAT(st.message(), HasSubstr(std::string(what) + ": refused")) << st.ToString();
    EXPECT_THAT(st.message(), HasSubstr("--read-only")) << what;
  };
  refused((*ro)->CreateSession({.assembly = "a"}).status(), "CreateSession");
  refused((*ro)->FinishSession(id, SessionStatus::kEnded, 1, ""), "FinishSession");
  refused((*ro)->UpsertAssembly("a", "spec", "h"), "UpsertAssembly");
  refused((*ro)->AddAudit({.action = "x"}), "AddAudit");
  refused((*ro)->DeleteSession(id, 1).status(), "DeleteSession");
  EXPECT_FALSE((*ro)->EnqueueFrame({id, 30, 30 * kTickUs, Blob(30, 64)}));
  EXPECT_FALSE((*ro)->EnqueueInput({.session_id = id}));
  EXPECT_FALSE((*ro)->EnqueueEvent({.session_id = id}));
  EXPECT_TRUE((*ro)->Flush().ok());
  EXPECT_EQ((*ro)->writer_stats().batches, 0);
  ro->reset();
  // The read-write database saw none of it: still live, 30 frames, no audit row.
  EXPECT_EQ((*rw)->GetSession(id)->status, SessionStatus::kLive);
  EXPECT_EQ((*rw)->GetSession(id)->frame_count, 30);
  EXPECT_TRUE((*rw)->ListAudit(0, 10).value().empty());
  // SQLite has no read-only open.
  EXPECT_EQ(Database::Open("unused.db", {.read_only = true}).status().code(),
            Code::kInvalidArgument);
}

// --- Bad URLs (issue 18 item 1): a clear error at Open, within seconds, naming the host.

class BadUrlTest : public ::testing::Test {
 protected:
  Status OpenFails(const std::string& url, double max_seconds) {
    const auto t0 = std::chrono::steady_clock::now();
    auto db = Database::Open(url);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(s, max_seconds) << url;
    EXPECT_FALSE(db.ok()) << url;
    if (db.ok()) return Status::Ok();
    EXPECT_THAT(db.status().message(), ::testing::Not(HasSubstr("secret"))) << "password leaked";
    return db.status();
  }
  democap::testing::PgServer* Server() {
    std::string why;
    auto* server = democap::testing::PgServer::Shared(&why);
    if (!server) ADD_FAILURE() << why;
    return server;
  }
};

TEST_F(BadUrlTest, UnreachableHostTimesOut) {
  // TEST-NET-1 (RFC 5737): routed nowhere; either no route at once or the connect_timeout.
  Status st = OpenFails("postgresql://u:secret@192.0.2.1:5432/x?connect_timeout=2", 6);
  EXPECT_EQ(st.code(), Code::kUnavailable);
  EXPECT_THAT(st.message(), HasSubstr("192.0.2.1"));
  EXPECT_THAT(st.message(), HasSubstr("cannot connect"));
}

TEST_F(BadUrlTest, WrongPortIsRefused) {
  Status st = OpenFails("postgresql://u:secret@127.0.0.1:1/x", 6);
  EXPECT_EQ(st.code(), Code::kUnavailable);
  EXPECT_THAT(st.message(), HasSubstr("127.0.0.1"));
  EXPECT_THAT(st.message(), HasSubstr("refused"));
}

TEST_F(BadUrlTest, MalformedUrl) {
  Status st = OpenFails("postgresql://u:secret@127.0.0.1:notaport/x?nosuchoption=1", 6);
  EXPECT_EQ(st.code(), Code::kInvalidArgument) << st.ToString();
}

TEST_F(BadUrlTest, WrongPasswordAndMissingDatabase) {
  std::string why;
  auto* server = democap::testing::PgServer::Shared(&why);
  if (!server && why.starts_with("SKIP")) GTEST_SKIP() << why;
  ASSERT_TRUE(server) << why;
  const std::string host = "@127.0.0.1:" + std::to_string(server->port());
  Status st = OpenFails("postgresql://" + server->user() + ":secret" + host + "/postgres", 6);
  EXPECT_EQ(st.code(), Code::kUnavailable);
  EXPECT_THAT(st.message(), HasSubstr("password authentication failed"));
  EXPECT_THAT(st.message(), HasSubstr("127.0.0.1"));
  st = OpenFails(server->Url("nosuchdb"), 6);
  EXPECT_EQ(st.code(), Code::kUnavailable);
  EXPECT_THAT(st.message(), HasSubstr("\"nosuchdb\" does not exist"));
}

}  // namespace
}  // namespace democap::storage
