// Database's audit rows and DeleteSession (issue 15 item 3): the rows come
// back newest first and filtered; a delete removes a session's frames,
// inputs and events, keeps its row, refuses live and deleted sessions, and
// gives the pages back (incremental_vacuum on a new file, VACUUM on a file
// without auto-vacuum); the file and its WAL are created mode 600.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <filesystem>

#include "storage/database.h"
#include "tests/storage/test_util.h"

namespace democap::storage {
namespace {

using testing::Blob;
using testing::TempDir;

int64_t Stored(Database& db, int frames) {
  auto id = db.CreateSession(NewSession{.assembly = "a", .name = "n", .operator_name = "o"});
  EXPECT_TRUE(id.ok());
  for (int t = 0; t < frames; ++t) {
    EXPECT_TRUE(db.EnqueueFrame(FrameRecord{*id, t, t * 20'000, Blob(*id * 7919 + t, 2048)}));
    EXPECT_TRUE(db.EnqueueInput(InputRecord{*id, t, static_cast<uint64_t>(t), 1, true, t, "x"}));
  }
  EXPECT_TRUE(db.EnqueueEvent(EventRecord{*id, 1, 3, "e"}));
  EXPECT_TRUE(db.Flush().ok());
  EXPECT_TRUE(db.FinishSession(*id, SessionStatus::kEnded, 2, "").ok());
  return *id;
}

TEST(Audit, RowsNewestFirstAndBySession) {
  TempDir dir;
  auto db = Database::Open(dir.File("a.db"));
  ASSERT_TRUE(db.ok());
  for (int i = 1; i <= 5; ++i)
    ASSERT_TRUE(
        (*db)
            ->AddAudit({.principal = "p" + std::to_string(i), .action = "create", .session = i % 2})
            .ok());
  auto all = (*db)->ListAudit(0, 100);
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 5u);
  EXPECT_EQ((*all)[0].principal, "p5");
  EXPECT_GT((*all)[0].time_us, 0);
  auto odd = (*db)->ListAudit(1, 2);
  ASSERT_TRUE(odd.ok());
  ASSERT_EQ(odd->size(), 2u);
  EXPECT_EQ((*odd)[0].principal, "p5");
  EXPECT_EQ((*odd)[1].principal, "p3");
  auto page = (*db)->ListAudit(0, 10, (*all)[1].id);
  ASSERT_TRUE(page.ok());
  EXPECT_EQ(page->size(), 3u);
  EXPECT_EQ((*db)->ListAudit(0, 0).status().code(), Code::kInvalidArgument);
}

TEST(Delete, RemovesRowsAndGivesTheSpaceBack) {
  TempDir dir;
  const std::string path = dir.File("d.db");
  auto db = Database::Open(path);
  ASSERT_TRUE(db.ok());
  namespace fs = std::filesystem;
  for (const char* suffix : {"", "-wal", "-shm"})
    EXPECT_EQ(fs::status(path + suffix).permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write)
        << suffix;
  const int64_t keep = Stored(**db, 500), gone = Stored(**db, 2000);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = (*db)->DeleteSession(gone, 99);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 2000);
  EXPECT_EQ(r->inputs, 2000);
  EXPECT_EQ(r->events, 1);
  EXPECT_EQ(r->reclaim, "incremental_vacuum");
  // 2000 frames of 2 KB: at least 4 MB of the file given back.
  EXPECT_LT(r->file_bytes_after, r->file_bytes_before - (4 << 20))
      << r->file_bytes_before << " -> " << r->file_bytes_after;
  std::printf("delete of 2000 frames: %lld -> %lld bytes in %.1f ms (incremental_vacuum)\n",
              static_cast<long long>(r->file_bytes_before),
              static_cast<long long>(r->file_bytes_after), ms);
  auto row = (*db)->GetSession(gone);
  ASSERT_TRUE(row.ok());
  EXPECT_EQ(row->frame_count, 0);
  int frames = 0;
  ASSERT_TRUE((*db)->ReadFrames(gone, 0, -1, [&](const FrameRecord&) { return ++frames; }).ok());
  EXPECT_EQ(frames, 0);
  ASSERT_TRUE((*db)->ReadFrames(keep, 0, -1, [&](const FrameRecord&) { return ++frames; }).ok());
  EXPECT_EQ(frames, 500);
  EXPECT_EQ((*db)->DeleteSession(gone, 100).status().code(), Code::kFailedPrecondition);
  EXPECT_EQ((*db)->DeleteSession(12345, 100).status().code(), Code::kNotFound);
  auto live = (*db)->CreateSession(NewSession{.assembly = "a"});
  ASSERT_TRUE(live.ok());
  EXPECT_EQ((*db)->DeleteSession(*live, 100).status().code(), Code::kFailedPrecondition);
}

// A file made before auto_vacuum (as by an older build): a full VACUUM.
TEST(Delete, OlderFileGetsAFullVacuum) {
  TempDir dir;
  const std::string path = dir.File("old.db");
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(
        sqlite3_exec(raw, "PRAGMA auto_vacuum=NONE; CREATE TABLE t (x)", nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(raw);
  }
  auto db = Database::Open(path);
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  const int64_t id = Stored(**db, 1000);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = (*db)->DeleteSession(id, 1);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->reclaim, "VACUUM");
  EXPECT_LT(r->file_bytes_after, r->file_bytes_before - (2 << 20));
  std::printf("delete of 1000 frames: %lld -> %lld bytes in %.1f ms (VACUUM)\n",
              static_cast<long long>(r->file_bytes_before),
              static_cast<long long>(r->file_bytes_after), ms);
}

}  // namespace
}  // namespace democap::storage
