#include "storage/database.h"

#include <dirent.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <limits>
#include <set>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/schema.h"
#include "tests/storage/test_util.h"

namespace democap::storage {
namespace {

using testing::Blob;
using ::testing::ElementsAre;
using ::testing::ElementsAreArray;
using ::testing::HasSubstr;
using testing::QueryText;
using testing::TempDir;

constexpr int64_t kTickUs = 20'000;

// Long enough that no batch commits by itself during a test.
constexpr DatabaseOptions kManualCommit{.batch_interval_ms = 600'000};

class DatabaseTest : public ::testing::Test {
 protected:
  std::unique_ptr<Database> Open(const DatabaseOptions& options = {}) {
    auto db = Database::Open(path_, options);
    EXPECT_TRUE(db.ok()) << db.status().ToString();
    return db.ok() ? std::move(db).value() : nullptr;
  }

  static int64_t NewLiveSession(Database& db, const std::string& assembly = "airplane",
                                const std::string& operator_name = "ann", int64_t created_us = 1) {
    auto id = db.CreateSession(NewSession{.assembly = assembly,
                                          .name = "demo",
                                          .operator_name = operator_name,
                                          .created_us = created_us});
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    return id.ok() ? *id : -1;
  }

  static FrameRecord Frame(int64_t session, int64_t tick, size_t size = 2048) {
    return FrameRecord{session, tick, tick * kTickUs, Blob(session * 1'000'003 + tick, size)};
  }

  static std::vector<FrameRecord> AllFrames(Database& db, int64_t session) {
    std::vector<FrameRecord> frames;
    Status status = db.ReadFrames(session, 0, -1, [&](const FrameRecord& f) {
      frames.push_back(f);
      return true;
    });
    EXPECT_TRUE(status.ok()) << status.ToString();
    return frames;
  }

  static std::vector<int64_t> Ticks(const std::vector<FrameRecord>& frames) {
    std::vector<int64_t> ticks;
    for (const auto& f : frames) ticks.push_back(f.tick);
    return ticks;
  }

  static std::vector<int64_t> Range(int64_t from, int64_t to_exclusive) {
    std::vector<int64_t> v;
    for (int64_t i = from; i < to_exclusive; ++i) v.push_back(i);
    return v;
  }

  TempDir dir_;
  const std::string path_ = dir_.File("democap.db");
};

TEST_F(DatabaseTest, CreatesSchemaInAnEmptyFile) {
  std::ofstream(path_).close();
  ASSERT_EQ(std::filesystem::file_size(path_), 0u);
  auto db = Open();
  ASSERT_TRUE(db);
  EXPECT_EQ(QueryText(path_, "SELECT version FROM schema_version"),
            std::to_string(internal::SchemaVersion()));
  EXPECT_EQ(QueryText(path_, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(QueryText(path_, "PRAGMA page_size"), "16384");
  EXPECT_EQ(QueryText(path_,
                      "SELECT group_concat(name, ',') FROM (SELECT name FROM sqlite_schema "
                      "WHERE type = 'table' ORDER BY name)"),
            "assemblies,audit,events,frames,inputs,schema_version,sessions");
  // 2: INCREMENTAL, so DeleteSession gives pages back without a VACUUM.
  EXPECT_EQ(QueryText(path_, "PRAGMA auto_vacuum"), "2");
  // frames is a rowid table (not WITHOUT ROWID), unique by (session, tick).
  EXPECT_EQ(QueryText(path_, "SELECT count(*) FROM pragma_index_list('frames') WHERE \"unique\""),
            "1");
  EXPECT_EQ(db->interrupted_on_open(), 0);
}

TEST_F(DatabaseTest, ReopenKeepsDataAndSchemaVersion) {
  int64_t id;
  {
    auto db = Open();
    id = NewLiveSession(*db);
    for (int t = 0; t < 10; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
    ASSERT_TRUE(db->FinishSession(id, SessionStatus::kEnded, 99, "stats").ok());
  }
  auto db = Open();
  EXPECT_EQ(QueryText(path_, "SELECT version FROM schema_version"),
            std::to_string(internal::SchemaVersion()));
  auto session = db->GetSession(id);
  ASSERT_TRUE(session.ok()) << session.status().ToString();
  EXPECT_EQ(session->status, SessionStatus::kEnded);
  EXPECT_EQ(session->frame_count, 10);
  auto frames = AllFrames(*db, id);
  ASSERT_EQ(frames.size(), 10u);
  for (int t = 0; t < 10; ++t) EXPECT_EQ(frames[t].data, Frame(id, t).data) << t;
  EXPECT_GT(NewLiveSession(*db), id);
}

TEST_F(DatabaseTest, RefusesANewerSchema) {
  Open().reset();
  EXPECT_EQ(QueryText(path_, "UPDATE schema_version SET version = 99 RETURNING version"), "99");
  auto db = Database::Open(path_);
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), Code::kFailedPrecondition);
  EXPECT_THAT(db.status().message(), HasSubstr(path_));
  EXPECT_THAT(db.status().message(), HasSubstr("99"));
}

TEST_F(DatabaseTest, LiveSessionsBecomeInterruptedOnReopen) {
  int64_t live, ended, failed;
  {
    auto db = Open();
    live = NewLiveSession(*db);
    ended = NewLiveSession(*db);
    failed = NewLiveSession(*db);
    for (int t = 0; t < 5; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(live, t)));
    ASSERT_TRUE(db->FinishSession(ended, SessionStatus::kEnded, 1234, "s").ok());
    ASSERT_TRUE(db->FinishSession(failed, SessionStatus::kFailed, 5678, "").ok());
  }
  {
    auto db = Open();
    EXPECT_EQ(db->interrupted_on_open(), 1);
    auto l = db->GetSession(live);
    ASSERT_TRUE(l.ok());
    EXPECT_EQ(l->status, SessionStatus::kInterrupted);
    EXPECT_EQ(l->ended_us, 0);
    EXPECT_EQ(l->frame_count, 5);
    EXPECT_EQ(l->last_tick, 4);
    EXPECT_EQ(db->GetSession(ended)->status, SessionStatus::kEnded);
    EXPECT_EQ(db->GetSession(ended)->ended_us, 1234);
    EXPECT_EQ(db->GetSession(failed)->status, SessionStatus::kFailed);
  }
  EXPECT_EQ(Open()->interrupted_on_open(), 0);
}

TEST_F(DatabaseTest, SessionRoundTrip) {
  auto db = Open();
  const NewSession in{.assembly = "airplane",
                      .name = "Zürich run 3",
                      .operator_name = "ann",
                      .created_us = 1'700'000'000'123'456,
                      .settings = std::string("\0\x01settings\xff", 12),
                      .resimulated_from = "17"};
  auto id = db->CreateSession(in);
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  auto s = db->GetSession(*id);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->id, *id);
  EXPECT_EQ(s->assembly, in.assembly);
  EXPECT_EQ(s->name, in.name);
  EXPECT_EQ(s->operator_name, in.operator_name);
  EXPECT_EQ(s->status, SessionStatus::kLive);
  EXPECT_EQ(s->created_us, in.created_us);
  EXPECT_EQ(s->ended_us, 0);
  EXPECT_EQ(s->frame_count, 0);
  EXPECT_EQ(s->last_tick, -1);
  EXPECT_EQ(s->settings, in.settings);
  EXPECT_EQ(s->stats, "");
  EXPECT_EQ(s->resimulated_from, "17");

  const std::string stats("\x08\x00\x10\x05", 4);
  ASSERT_TRUE(db->FinishSession(*id, SessionStatus::kEnded, in.created_us + 5, stats).ok());
  s = db->GetSession(*id);
  EXPECT_EQ(s->status, SessionStatus::kEnded);
  EXPECT_EQ(s->ended_us, in.created_us + 5);
  EXPECT_EQ(s->stats, stats);

  EXPECT_EQ(db->FinishSession(*id + 1, SessionStatus::kEnded, 0, "").code(), Code::kNotFound);
  EXPECT_EQ(db->FinishSession(*id, SessionStatus::kLive, 0, "").code(), Code::kInvalidArgument);
  auto missing = db->GetSession(*id + 1);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Code::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr(path_));
}

TEST_F(DatabaseTest, FramesRoundTripWithExactBytes) {
  auto db = Open();
  const int64_t a = NewLiveSession(*db), b = NewLiveSession(*db);
  std::mt19937 rng(7);
  std::vector<FrameRecord> expected;
  for (int t = 0; t < 500; ++t) {
    // Sizes from empty to past a 4 KB page, interleaved with a second session.
    expected.push_back(Frame(a, t, t == 3 ? 0 : rng() % 5000));
    ASSERT_TRUE(db->EnqueueFrame(expected.back()));
    ASSERT_TRUE(db->EnqueueFrame(Frame(b, t, 100)));
  }
  ASSERT_TRUE(db->Flush().ok());

  auto frames = AllFrames(*db, a);
  ASSERT_EQ(frames.size(), expected.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].session_id, a);
    EXPECT_EQ(frames[i].tick, expected[i].tick);
    EXPECT_EQ(frames[i].time_us, expected[i].time_us);
    ASSERT_EQ(frames[i].data, expected[i].data) << "tick " << i;
  }
  EXPECT_EQ(db->GetSession(a)->frame_count, 500);
  EXPECT_EQ(db->GetSession(a)->last_tick, 499);
  EXPECT_EQ(db->GetSession(b)->frame_count, 500);

  std::vector<FrameRecord> range;
  auto collect = [&](const FrameRecord& f) {
    range.push_back(f);
    return true;
  };
  ASSERT_TRUE(db->ReadFrames(a, 100, 199, collect).ok());
  EXPECT_EQ(Ticks(range), Range(100, 200));

  range.clear();
  ASSERT_TRUE(db->ReadFramesByTime(a, 10 * kTickUs, 20 * kTickUs, collect).ok());
  EXPECT_EQ(Ticks(range), Range(10, 21));
  range.clear();
  ASSERT_TRUE(db->ReadFramesByTime(a, 495 * kTickUs + 1, -1, collect).ok());
  EXPECT_EQ(Ticks(range), Range(496, 500));

  int calls = 0;
  ASSERT_TRUE(db->ReadFrames(a, 0, -1, [&](const FrameRecord&) { return ++calls < 5; }).ok());
  EXPECT_EQ(calls, 5);

  calls = 0;
  EXPECT_TRUE(db->ReadFrames(a, 600, 700, [&](const FrameRecord&) {
                  ++calls;
                  return true;
                }).ok());
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(db->ReadFrames(b + 1, 0, -1, collect).code(), Code::kNotFound);
}

TEST_F(DatabaseTest, InputsRoundTripInTickThenArrivalOrder) {
  auto db = Open();
  const int64_t id = NewLiveSession(*db);
  const std::vector<InputRecord> in = {
      {id, 0, std::numeric_limits<uint64_t>::max(), 1, false, 10, Blob(1, 300)},
      {id, 0, uint64_t{1} << 63, 2, true, 11, Blob(2, 0)},
      {id, 1, 7, 3, true, 12, Blob(3, 40)},
      {id, 2, 8, 1, true, 13, std::string("\0", 1)},
  };
  for (const auto& r : in) ASSERT_TRUE(db->EnqueueInput(r));
  ASSERT_TRUE(db->Flush().ok());
  std::vector<InputRecord> out;
  ASSERT_TRUE(db->ReadInputs(id, 0, -1, [&](const InputRecord& r) {
                  out.push_back(r);
                  return true;
                }).ok());
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(out[i].session_id, in[i].session_id);
    EXPECT_EQ(out[i].tick, in[i].tick);
    EXPECT_EQ(out[i].sequence, in[i].sequence) << i;
    EXPECT_EQ(out[i].side, in[i].side);
    EXPECT_EQ(out[i].applied, in[i].applied);
    EXPECT_EQ(out[i].received_us, in[i].received_us);
    EXPECT_EQ(out[i].data, in[i].data);
  }
  std::vector<int64_t> ticks;
  ASSERT_TRUE(db->ReadInputs(id, 1, 1, [&](const InputRecord& r) {
                  ticks.push_back(r.tick);
                  return true;
                }).ok());
  EXPECT_THAT(ticks, ElementsAre(1));
  EXPECT_EQ(db->writer_stats().inputs_written, 4);
}

TEST_F(DatabaseTest, EventsRoundTripAndFilterByKind) {
  auto db = Open();
  const int64_t id = NewLiveSession(*db);
  // (tick, kind): enqueued out of tick order to show that reads come back by tick.
  const std::vector<std::pair<int64_t, int32_t>> events = {{5, 7}, {1, 1}, {5, 8}, {9, 7}, {3, 9}};
  for (size_t i = 0; i < events.size(); ++i) {
    ASSERT_TRUE(db->EnqueueEvent({id, events[i].first, events[i].second, Blob(i, 50)}));
  }
  ASSERT_TRUE(db->Flush().ok());
  auto read = [&](const std::vector<int32_t>& kinds) {
    std::vector<std::pair<int64_t, int32_t>> out;
    Status status = db->ReadEvents(id, kinds, [&](const EventRecord& e) {
      out.emplace_back(e.tick, e.kind);
      size_t i = std::find(events.begin(), events.end(), out.back()) - events.begin();
      EXPECT_EQ(e.data, Blob(i, 50));
      return true;
    });
    EXPECT_TRUE(status.ok()) << status.ToString();
    return out;
  };
  using P = std::pair<int64_t, int32_t>;
  EXPECT_THAT(read({}), ElementsAre(P{1, 1}, P{3, 9}, P{5, 7}, P{5, 8}, P{9, 7}));
  EXPECT_THAT(read({7}), ElementsAre(P{5, 7}, P{9, 7}));
  EXPECT_THAT(read({9, 1}), ElementsAre(P{1, 1}, P{3, 9}));
  EXPECT_THAT(read({42}), ElementsAre());
  EXPECT_EQ(db->ReadEvents(id + 1, {}, [](const EventRecord&) { return true; }).code(),
            Code::kNotFound);
}

TEST_F(DatabaseTest, ListSessionsFiltersAndPages) {
  auto db = Open();
  const std::vector<std::string> assemblies = {"airplane", "cassette"};
  const std::vector<std::string> operators = {"ann", "bob", "cy"};
  std::vector<SessionRecord> all;  // oldest first
  for (int i = 0; i < 25; ++i) {
    SessionRecord r;
    r.assembly = assemblies[i % 2];
    r.operator_name = operators[i % 3];
    r.created_us = 1000 * (i + 1);
    r.id = NewLiveSession(*db, r.assembly, r.operator_name, r.created_us);
    if (i % 4 == 1) {
      r.status = SessionStatus::kEnded;
      ASSERT_TRUE(db->FinishSession(r.id, r.status, r.created_us + 1, "").ok());
    }
    all.push_back(r);
  }
  auto ids = [](const std::vector<SessionRecord>& v) {
    std::vector<int64_t> out;
    for (const auto& r : v) out.push_back(r.id);
    return out;
  };
  // The expected answer, computed without SQL.
  auto expect = [&](const SessionFilter& f) {
    std::vector<int64_t> out;
    for (auto it = all.rbegin(); it != all.rend() && static_cast<int>(out.size()) < f.limit; ++it) {
      if ((f.before_id && it->id >= f.before_id) || (f.status && it->status != *f.status) ||
          (!f.assembly.empty() && it->assembly != f.assembly) ||
          (!f.operator_name.empty() && it->operator_name != f.operator_name) ||
          (f.created_after_us && it->created_us <= f.created_after_us) ||
          (f.created_before_us && it->created_us >= f.created_before_us)) {
        continue;
      }
      out.push_back(it->id);
    }
    return out;
  };
  auto list = [&](const SessionFilter& f) {
    auto result = db->ListSessions(f);
    EXPECT_TRUE(result.ok()) << result.status().ToString();
    return result.ok() ? ids(*result) : std::vector<int64_t>{};
  };

  const std::vector<SessionFilter> filters = {
      {},
      {.limit = 3},
      {.status = SessionStatus::kEnded},
      {.status = SessionStatus::kLive, .assembly = "cassette"},
      {.assembly = "airplane", .operator_name = "bob"},
      {.operator_name = "cy", .created_after_us = 5000, .created_before_us = 20'000},
      {.created_after_us = 24'000},
      {.status = SessionStatus::kFailed},
      {.before_id = all[10].id},
  };
  for (const auto& f : filters) {
    EXPECT_EQ(list(f), expect(f)) << "limit " << f.limit << " assembly " << f.assembly;
  }
  EXPECT_EQ(list({}).size(), 25u);
  EXPECT_EQ(list({.created_after_us = 24'000}).size(), 1u);  // exclusive bound: only 25'000
  EXPECT_EQ(list({.status = SessionStatus::kEnded}).size(), 6u);

  // Paging by the last id seen returns every session once, newest first.
  std::vector<int64_t> paged;
  SessionFilter page{.limit = 10};
  for (int pages = 0;; ++pages) {
    ASSERT_LT(pages, 5);
    auto got = list(page);
    if (got.empty()) break;
    EXPECT_LE(got.size(), 10u);
    paged.insert(paged.end(), got.begin(), got.end());
    page.before_id = got.back();
  }
  EXPECT_EQ(paged, expect({.limit = 100}));
  EXPECT_TRUE(std::is_sorted(paged.rbegin(), paged.rend()));

  auto full = db->ListSessions({.assembly = "airplane", .limit = 1});
  ASSERT_TRUE(full.ok());
  ASSERT_EQ(full->size(), 1u);
  EXPECT_EQ((*full)[0].created_us, all[24].created_us);
  EXPECT_EQ((*full)[0].name, "demo");
  EXPECT_EQ(db->ListSessions({.limit = 0}).status().code(), Code::kInvalidArgument);
}

TEST_F(DatabaseTest, UpsertAssemblyReplaces) {
  auto db = Open();
  ASSERT_TRUE(db->UpsertAssembly("airplane", std::string("spec\0v1", 7), "h1").ok());
  auto a = db->GetAssembly("airplane");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->spec, std::string("spec\0v1", 7));
  EXPECT_EQ(a->content_hash, "h1");
  ASSERT_TRUE(db->UpsertAssembly("airplane", "spec v2", "h2").ok());
  auto b = db->GetAssembly("airplane");
  EXPECT_EQ(b->spec, "spec v2");
  EXPECT_EQ(b->content_hash, "h2");
  EXPECT_GE(b->updated_us, a->updated_us);
  EXPECT_EQ(QueryText(path_, "SELECT count(*) FROM assemblies"), "1");
  EXPECT_EQ(db->GetAssembly("cassette").status().code(), Code::kNotFound);
}

TEST_F(DatabaseTest, FlushCommitsEverythingQueuedBeforeIt) {
  auto db = Open(kManualCommit);
  const int64_t id = NewLiveSession(*db);
  for (int t = 0; t < 100; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
  ASSERT_TRUE(db->EnqueueEvent({id, 0, 1, "e"}));
  // Queued, not committed: readers see nothing yet.
  EXPECT_EQ(db->GetSession(id)->frame_count, 0);
  EXPECT_TRUE(AllFrames(*db, id).empty());
  EXPECT_EQ(db->writer_stats().frames_written, 0);
  EXPECT_GT(db->writer_stats().queued_bytes, 100 * 2048);

  ASSERT_TRUE(db->Flush().ok());
  const WriterStats stats = db->writer_stats();
  EXPECT_EQ(stats.frames_written, 100);
  EXPECT_EQ(stats.events_written, 1);
  EXPECT_EQ(stats.batches, 1);  // one transaction for the lot
  EXPECT_EQ(stats.queued_bytes, 0);
  EXPECT_EQ(db->GetSession(id)->frame_count, 100);
  EXPECT_EQ(db->GetSession(id)->last_tick, 99);
  EXPECT_EQ(Ticks(AllFrames(*db, id)), Range(0, 100));
  ASSERT_TRUE(db->Flush().ok());
  EXPECT_EQ(db->writer_stats().batches, 1);  // nothing queued, nothing committed
}

TEST_F(DatabaseTest, SyncCallsCommitWhatIsQueuedBeforeThem) {
  auto db = Open(kManualCommit);
  const int64_t a = NewLiveSession(*db);
  for (int t = 0; t < 20; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(a, t)));
  NewLiveSession(*db);
  EXPECT_EQ(db->GetSession(a)->frame_count, 20);
  ASSERT_TRUE(db->EnqueueFrame(Frame(a, 20)));
  ASSERT_TRUE(db->FinishSession(a, SessionStatus::kEnded, 1, "").ok());
  EXPECT_EQ(db->GetSession(a)->frame_count, 21);
}

TEST_F(DatabaseTest, BatchesCommitOnTheIntervalWithoutFlush) {
  auto db = Open({.batch_interval_ms = 20});
  const int64_t id = NewLiveSession(*db);
  for (int t = 0; t < 10; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (db->GetSession(id)->frame_count < 10 && std::chrono::steady_clock::now() < deadline) {
    // Polls the committed count (a wait on state, bounded): a Flush would commit the batch
    // itself, and what is tested is that the interval alone does.
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(db->GetSession(id)->frame_count, 10);
  EXPECT_GE(db->writer_stats().batches, 1);
}

TEST_F(DatabaseTest, DestructorCommitsTheQueue) {
  int64_t id;
  {
    auto db = Open(kManualCommit);
    id = NewLiveSession(*db);
    for (int t = 0; t < 50; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
  }
  auto db = Open();
  EXPECT_EQ(Ticks(AllFrames(*db, id)), Range(0, 50));
}

TEST_F(DatabaseTest, FullQueueRejectsAndCountsWithoutLosingAcceptedRecords) {
  constexpr size_t kBound = 64 << 10;
  auto db = Open({.max_queued_bytes = kBound, .batch_interval_ms = 600'000});
  const int64_t id = NewLiveSession(*db);
  ASSERT_TRUE(db->Flush().ok());

  // Hold SQLite's write lock from outside so that the writer is stuck in its batch: what it
  // holds still counts against the bound, so the queue fills deterministically.
  sqlite3* blocker = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &blocker), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(blocker, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  std::vector<int64_t> accepted;
  int rejected = 0;
  for (int t = 0; t < 200; ++t) {
    if (db->EnqueueFrame(Frame(id, t))) {
      accepted.push_back(t);
    } else {
      ++rejected;
    }
  }
  const int inputs_rejected = db->EnqueueInput({id, 0, 1, 1, true, 0, Blob(0, 2048)}) ? 0 : 1;
  const WriterStats blocked = db->writer_stats();
  ASSERT_EQ(sqlite3_exec(blocker, "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(blocker);

  EXPECT_GE(accepted.size(), 10u);  // 64 KB holds ~29 frames of 2 KB
  EXPECT_LE(accepted.size() * 2048, kBound);
  EXPECT_EQ(accepted.size() + rejected, 200u);
  EXPECT_EQ(blocked.frames_rejected, rejected);
  EXPECT_EQ(blocked.inputs_rejected, inputs_rejected);
  EXPECT_EQ(inputs_rejected, 1);
  EXPECT_LE(blocked.queued_bytes, static_cast<int64_t>(kBound));

  ASSERT_TRUE(db->Flush().ok());
  const auto frames = AllFrames(*db, id);
  EXPECT_EQ(Ticks(frames), accepted);
  for (const auto& f : frames) ASSERT_EQ(f.data, Frame(id, f.tick).data);
  EXPECT_EQ(db->GetSession(id)->frame_count, static_cast<int64_t>(accepted.size()));
  EXPECT_EQ(db->writer_stats().write_errors, 0);
  EXPECT_EQ(db->writer_stats().queued_bytes, 0);
  EXPECT_EQ(QueryText(path_, "PRAGMA integrity_check"), "ok");
  // Room again once the batch has committed.
  EXPECT_TRUE(db->EnqueueFrame(Frame(id, 1000)));
}

TEST_F(DatabaseTest, RecordLargerThanTheQueueIsRejected) {
  auto db = Open({.max_queued_bytes = 4096});
  const int64_t id = NewLiveSession(*db);
  EXPECT_FALSE(db->EnqueueFrame(Frame(id, 0, 8192)));
  EXPECT_FALSE(db->EnqueueEvent({id, 0, 1, Blob(0, 8192)}));
  EXPECT_TRUE(db->EnqueueFrame(Frame(id, 1, 1000)));
  ASSERT_TRUE(db->Flush().ok());
  const WriterStats stats = db->writer_stats();
  EXPECT_EQ(stats.frames_rejected, 1);
  EXPECT_EQ(stats.events_rejected, 1);
  EXPECT_EQ(stats.frames_written, 1);
  EXPECT_EQ(Ticks(AllFrames(*db, id)), std::vector<int64_t>{1});
}

TEST_F(DatabaseTest, RefusedRowIsDroppedAloneAndReportedOnce) {
  auto db = Open(kManualCommit);
  const int64_t id = NewLiveSession(*db);
  for (int t = 0; t < 10; ++t) ASSERT_TRUE(db->EnqueueFrame(Frame(id, t)));
  ASSERT_TRUE(db->EnqueueFrame(FrameRecord{id, 5, 0, "duplicate tick"}));
  ASSERT_TRUE(db->EnqueueFrame(Frame(id + 100, 0)));                     // no such session
  ASSERT_TRUE(db->EnqueueEvent(EventRecord{id + 100, 0, 1, "orphan"}));  // no such session
  ASSERT_TRUE(db->EnqueueEvent(EventRecord{id, 3, 1, "kept"}));
  Status flushed = db->Flush();
  EXPECT_EQ(flushed.code(), Code::kInvalidArgument);
  EXPECT_THAT(flushed.message(), HasSubstr("UNIQUE"));
  EXPECT_TRUE(db->Flush().ok());

  const WriterStats stats = db->writer_stats();
  EXPECT_EQ(stats.write_errors, 3);
  EXPECT_EQ(stats.records_dropped, 3);
  EXPECT_EQ(stats.frames_written, 10);
  EXPECT_EQ(stats.events_written, 1);
  const auto frames = AllFrames(*db, id);
  ASSERT_EQ(Ticks(frames), Range(0, 10));
  EXPECT_EQ(frames[5].data, Frame(id, 5).data);  // the first tick 5 stays
  EXPECT_EQ(db->GetSession(id)->frame_count, 10);
  EXPECT_EQ(db->GetSession(id + 100).status().code(), Code::kNotFound);
}

TEST_F(DatabaseTest, ReadersRunConcurrentlyWithTheWriter) {
  constexpr int kFrames = 3000;
  auto db = Open({.batch_interval_ms = 5});
  const int64_t id = NewLiveSession(*db);
  std::atomic<bool> done{false};
  std::atomic<int> bad{0};
  std::vector<std::thread> readers;
  std::vector<int> reads(3, 0);
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&, r] {
      int64_t seen = 0;
      for (bool last = false; !last;) {
        last = done.load();
        const int64_t counted = db->GetSession(id)->frame_count;
        int64_t next = 0;
        Status status = db->ReadFrames(id, 0, -1, [&](const FrameRecord& f) {
          // Every snapshot is a prefix of the ticks, with the bytes that were written.
          if (f.tick != next++ || f.data != Frame(id, f.tick, 512).data) ++bad;
          return true;
        });
        if (!status.ok() || next < seen || next < counted) ++bad;
        seen = next;
        ++reads[r];
      }
      if (seen != kFrames) ++bad;
    });
  }
  for (int t = 0; t < kFrames; ++t) {
    while (!db->EnqueueFrame(Frame(id, t, 512))) std::this_thread::yield();
    // Part of the test: a writer throttled so that the readers' snapshots fall mid-write.
    if (t % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(db->Flush().ok());
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(bad.load(), 0);
  for (int r : reads) EXPECT_GE(r, 2);
  EXPECT_GE(db->writer_stats().batches, 2);
}

TEST_F(DatabaseTest, BadPathNamesThePath) {
  const std::string path = dir_.File("no/such/dir/democap.db");
  auto db = Database::Open(path);
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), Code::kIoError);
  EXPECT_THAT(db.status().message(), HasSubstr(path));
  EXPECT_THAT(db.status().message(), HasSubstr("unable to open"));
}

TEST_F(DatabaseTest, NotADatabaseNamesThePath) {
  std::ofstream(path_) << std::string(8192, 'x');
  auto db = Database::Open(path_);
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), Code::kIoError);
  EXPECT_THAT(db.status().message(), HasSubstr(path_));
  EXPECT_THAT(db.status().message(), HasSubstr("not a database"));
}

TEST_F(DatabaseTest, RejectsBadOptions) {
  EXPECT_EQ(Database::Open(path_, {.batch_interval_ms = 0}).status().code(),
            Code::kInvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(path_));
}

int CountThreadsNamed(const std::string& name) {
  int count = 0;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::string comm;
    std::ifstream(task.path() / "comm") >> comm;
    count += comm == name;
  }
  return count;
}

TEST_F(DatabaseTest, OneNamedWriterThreadPerDatabase) {
  EXPECT_EQ(CountThreadsNamed("democap-writer"), 0);
  auto a = Open();
  TempDir other;
  auto b = Database::Open(other.File("b.db"));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(CountThreadsNamed("democap-writer"), 2);
  a.reset();
  EXPECT_EQ(CountThreadsNamed("democap-writer"), 1);
}

}  // namespace
}  // namespace democap::storage
