// Faults injected through the public API: kill -9 while writing, and a full disk.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <iostream>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/database.h"
#include "tests/storage/test_util.h"

namespace democap::storage {
namespace {

using testing::Blob;
using ::testing::HasSubstr;
using testing::QueryText;
using testing::TempDir;

std::string FrameData(int64_t session, int64_t tick) { return Blob(session << 32 | tick, 2048); }

// The child of the crash test: records a new session as fast as the writer takes it and, after
// every Flush, tells the parent the last tick known committed. Never returns.
[[noreturn]] void RecordUntilKilled(const std::string& path, int fd) {
  auto db = Database::Open(path, {.batch_interval_ms = 20});
  if (!db.ok()) _exit(2);
  auto id = (*db)->CreateSession({.assembly = "airplane", .name = "crash"});
  if (!id.ok()) _exit(3);
  for (int64_t tick = 0;; ++tick) {
    // Retried when the queue is full, so that ticks stay contiguous; the 1 ms back-off after a
    // refusal (observed state) only keeps the child from spinning while the writer commits.
    while (!(*db)->EnqueueFrame({*id, tick, tick * 20'000, FrameData(*id, tick)})) usleep(1000);
    while (!(*db)->EnqueueInput({*id, tick, static_cast<uint64_t>(tick), 1, true, 0, "in"})) {
      usleep(1000);
    }
    if (tick % 200 == 199) {
      if (!(*db)->Flush().ok()) _exit(4);
      if (write(fd, &tick, sizeof tick) != sizeof tick) _exit(5);
    }
  }
}

// Forks a RecordUntilKilled child and SIGKILLs it `after` its first report. Returns the last
// tick it reported committed; -1 (and a test failure) if something went wrong.
int64_t RecordAndKill(const std::string& path, std::chrono::milliseconds after) {
  using Clock = std::chrono::steady_clock;
  int fds[2];
  if (pipe(fds) != 0) ADD_FAILURE() << "pipe";
  fflush(nullptr);  // or the child's first log line would repeat what the parent buffered
  const pid_t child = fork();
  if (child == 0) {
    close(fds[0]);
    RecordUntilKilled(path, fds[1]);
  }
  close(fds[1]);
  int64_t committed = -1;
  auto read_reports_until = [&](Clock::time_point deadline) {
    pollfd p{fds[0], POLLIN, 0};
    while (Clock::now() < deadline) {
      if (poll(&p, 1, 10) <= 0) continue;
      int64_t tick;
      if (read(fds[0], &tick, sizeof tick) != sizeof tick) return;  // the child is gone
      committed = tick;
    }
  };
  const auto start = Clock::now();
  while (committed < 0 && Clock::now() - start < std::chrono::seconds(20)) {
    read_reports_until(Clock::now() + std::chrono::milliseconds(100));
  }
  if (committed >= 0) read_reports_until(Clock::now() + after);
  kill(child, SIGKILL);
  int wstatus = 0;
  waitpid(child, &wstatus, 0);
  EXPECT_TRUE(WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGKILL)
      << "child exited with " << WEXITSTATUS(wstatus);
  for (int64_t tick; read(fds[0], &tick, sizeof tick) == sizeof tick;) {
    committed = tick;  // reports written just before the kill
  }
  close(fds[0]);
  EXPECT_GE(committed, 0) << "the child never committed a batch";
  return committed;
}

// Checks what a killed child left of session `id`: interrupted, ticks contiguous from 0 with
// their bytes, counts that agree with the rows, and inputs a prefix in queue order (input t was
// queued right after frame t). Returns the number of frames.
int64_t CheckRecorded(Database& db, int64_t id) {
  auto session = db.GetSession(id);
  EXPECT_TRUE(session.ok()) << session.status().ToString();
  if (!session.ok()) return -1;
  EXPECT_EQ(session->status, SessionStatus::kInterrupted);
  int64_t frames = 0;
  Status read = db.ReadFrames(id, 0, -1, [&](const FrameRecord& f) {
    if (f.tick != frames || f.time_us != f.tick * 20'000 || f.data != FrameData(id, f.tick)) {
      ADD_FAILURE() << "session " << id << ": frame " << frames << " is tick " << f.tick
                    << " or has other bytes";
      return false;
    }
    ++frames;
    return true;
  });
  EXPECT_TRUE(read.ok()) << read.ToString();
  EXPECT_EQ(session->frame_count, frames);
  EXPECT_EQ(session->last_tick, frames - 1);
  int64_t inputs = 0;
  read = db.ReadInputs(id, 0, -1, [&](const InputRecord& in) {
    EXPECT_EQ(in.tick, inputs++);
    return true;
  });
  EXPECT_TRUE(read.ok()) << read.ToString();
  EXPECT_TRUE(inputs == frames || inputs == frames - 1) << inputs << " inputs, " << frames;
  return frames;
}

TEST(CrashTest, KillNineLosesAtMostWhatWasNotCommitted) {
  TempDir dir;
  const std::string path = dir.File("crash.db");
  const std::chrono::milliseconds kill_after[] = {std::chrono::milliseconds(1000),
                                                  std::chrono::milliseconds(300),
                                                  std::chrono::milliseconds(700)};
  std::vector<int64_t> stored;  // frames of each round's session
  for (int64_t id = 1; id <= 3; ++id) {
    const int64_t committed = RecordAndKill(path, kill_after[id - 1]);
    ASSERT_GE(committed, 0);
    EXPECT_EQ(QueryText(path, "PRAGMA integrity_check"), "ok");
    auto db = Database::Open(path);
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    EXPECT_EQ((*db)->interrupted_on_open(), 1);
    const int64_t frames = CheckRecorded(**db, id);
    EXPECT_GT(frames, committed);  // everything the child saw committed
    // Earlier crashes' sessions are exactly as they were.
    for (int64_t earlier = 1; earlier < id; ++earlier) {
      EXPECT_EQ(CheckRecorded(**db, earlier), stored[earlier - 1]) << "session " << earlier;
    }
    stored.push_back(frames);
    std::cout << "round " << id << ": child reported tick " << committed << " committed; " << frames
              << " frames stored\n";
  }
}

TEST(FullDiskTest, WriteErrorsAreReportedCountedAndLoseNothingCommitted) {
  TempDir dir;
  const std::string path = dir.File("full.db");
  {
    // 1 MB of pages: room for the schema and ~300 frames of 2 KB.
    auto db = Database::Open(path, {.batch_interval_ms = 600'000, .max_file_bytes = 1 << 20});
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    auto id = (*db)->CreateSession({.name = "full"});
    ASSERT_TRUE(id.ok());
    for (int t = 0; t < 100; ++t) ASSERT_TRUE((*db)->EnqueueFrame({*id, t, t, FrameData(1, t)}));
    ASSERT_TRUE((*db)->Flush().ok());

    // One batch of 1000 frames does not fit: it is rolled back whole.
    for (int t = 100; t < 1100; ++t) ASSERT_TRUE((*db)->EnqueueFrame({*id, t, t, FrameData(1, t)}));
    Status flushed = (*db)->Flush();
    EXPECT_EQ(flushed.code(), Code::kResourceExhausted);
    EXPECT_THAT(flushed.message(), HasSubstr(path));
    EXPECT_THAT(flushed.message(), HasSubstr("full"));
    const WriterStats stats = (*db)->writer_stats();
    EXPECT_GE(stats.write_errors, 1);
    EXPECT_EQ(stats.records_dropped, 1000);
    EXPECT_EQ(stats.frames_written, 100);
    EXPECT_EQ(stats.queued_bytes, 0);

    // Still serving: reads see the first batch, small writes still fit.
    EXPECT_TRUE((*db)->Flush().ok());
    EXPECT_EQ((*db)->GetSession(*id)->frame_count, 100);
    EXPECT_EQ((*db)->GetSession(*id)->last_tick, 99);
    ASSERT_TRUE((*db)->EnqueueFrame({*id, 100, 100, FrameData(1, 100)}));
    EXPECT_TRUE((*db)->Flush().ok());
    EXPECT_TRUE((*db)->FinishSession(*id, SessionStatus::kFailed, 1, "").ok());
  }
  EXPECT_EQ(QueryText(path, "PRAGMA integrity_check"), "ok");
  auto db = Database::Open(path);
  ASSERT_TRUE(db.ok());
  int64_t frames = 0;
  Status read = (*db)->ReadFrames(1, 0, -1, [&](const FrameRecord& f) {
    EXPECT_EQ(f.tick, frames++);
    EXPECT_EQ(f.data, FrameData(1, f.tick));
    return true;
  });
  ASSERT_TRUE(read.ok()) << read.ToString();
  EXPECT_EQ(frames, 101);
  EXPECT_EQ((*db)->GetSession(1)->status, SessionStatus::kFailed);
  // Without the limit the same batch now commits.
  for (int t = 101; t < 1100; ++t) ASSERT_TRUE((*db)->EnqueueFrame({1, t, t, FrameData(1, t)}));
  EXPECT_TRUE((*db)->Flush().ok());
  EXPECT_EQ((*db)->GetSession(1)->frame_count, 1100);
}

}  // namespace
}  // namespace democap::storage
