// Internal to storage/: the writer thread of a PgDatabase, its only writing connection. The
// same batching as the SQLite writer (writer.h): one transaction per batch_interval_ms or per
// min(max_queued_bytes / 4, 4 MB) queued, the same queue bound and counters. A batch is one
// binary COPY per table (docs/storage.md, "PostgreSQL"); a COPY that a row fails (duplicate
// tick, unknown session) is redone through a staging table that drops the refused rows alone.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "server/common/status.h"
#include "storage/database.h"
#include "storage/pg.h"

namespace democap::storage::internal {

class PgWriter {
 public:
  // Takes the migrated connection and starts the thread; `where` names the database.
  static std::unique_ptr<PgWriter> Start(PgConn conn, std::string where,
                                         const DatabaseOptions& options);
  // Commits everything queued and joins the thread.
  ~PgWriter();

  PgWriter(const PgWriter&) = delete;
  PgWriter& operator=(const PgWriter&) = delete;

  bool Enqueue(FrameRecord frame);
  bool Enqueue(InputRecord input);
  bool Enqueue(EventRecord event);

  // Runs fn(conn) on the writer thread after everything queued before has committed, outside
  // any transaction; returns its status. An error is logged and counted as a write error.
  Status Call(std::function<Status(PGconn*)> fn, bool count_errors = true);
  // The first asynchronous write error since the last Flush, once everything is committed.
  Status Flush();

  WriterStats stats() const;

 private:
  struct SyncOp {
    std::function<Status(PGconn*)> fn;
    std::promise<Status> done;
    bool count_errors = true;  // false for Flush: its error was counted when it happened
  };
  using Item = std::variant<FrameRecord, InputRecord, EventRecord, SyncOp*>;

  PgWriter(PgConn conn, std::string where, const DatabaseOptions& options);
  bool Push(Item item, size_t bytes, int64_t WriterStats::*rejected);

  // Writer thread only.
  void Run();
  void Write(std::vector<Item>& items);
  void Commit();     // writes frames_, inputs_, events_ in one transaction, then clears them
  void Reconnect();  // resets a broken connection
  Status WriteBatch();
  Status WriteFrames();
  Status WriteInputs();
  Status WriteEvents();
  void NoteError(Status error, int64_t count);
  void Publish();
  void LogErrors(bool force);

  const PgConn conn_;
  const std::string where_;
  const size_t max_queued_bytes_;
  const size_t wake_bytes_;
  const std::chrono::milliseconds interval_;
  const bool synchronous_normal_;

  // Writer thread only: the batch being written and what it did.
  std::vector<FrameRecord> frames_;
  std::vector<InputRecord> inputs_;
  std::vector<EventRecord> events_;
  struct FrameCounts {
    int64_t session = 0, frames = 0, last_tick = -1;
  };
  std::vector<FrameCounts> counts_;
  int64_t inserted_frames_ = 0, inserted_inputs_ = 0, inserted_events_ = 0;
  int64_t batch_dropped_ = 0;  // refused alone in the batch being written
  WriterStats delta_;
  size_t handled_bytes_ = 0;
  Status unreported_;
  int64_t unlogged_errors_ = 0, unlogged_dropped_ = 0;
  Status first_unlogged_;
  std::chrono::steady_clock::time_point next_log_;

  mutable std::mutex mu_;
  std::condition_variable wake_cv_;
  std::vector<Item> queue_;   // guarded by mu_
  size_t waiting_bytes_ = 0;  // guarded by mu_
  bool wake_ = false;         // guarded by mu_
  bool stop_ = false;         // guarded by mu_
  WriterStats stats_;         // guarded by mu_

  std::thread thread_;  // last
};

}  // namespace democap::storage::internal
