// Internal to storage/: the writer thread, the only writing connection of a Database.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <variant>
#include <vector>

#include "server/common/status.h"
#include "storage/database.h"
#include "storage/sqlite.h"

namespace democap::storage::internal {

class Writer {
 public:
  // Takes the migrated connection and starts the thread.
  static Result<std::unique_ptr<Writer>> Start(Connection db, const DatabaseOptions& options);
  // Commits everything queued and joins the thread.
  ~Writer();

  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  bool Enqueue(FrameRecord frame);
  bool Enqueue(InputRecord input);
  bool Enqueue(EventRecord event);

  Result<int64_t> CreateSession(const NewSession& session);
  Status FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                       const std::string& stats);
  Status UpsertAssembly(const std::string& name, const std::string& spec,
                        const std::string& content_hash);
  Status Flush();

  // Runs fn(db) on the writer thread after everything queued before has
  // committed, outside any transaction; returns its status (audit.cc).
  Status RunOnWriter(std::function<Status(sqlite3* db)> fn);

  WriterStats stats() const;

 private:
  // A synchronous call: runs on the writer thread between two batches.
  struct SyncOp {
    std::function<Status()> fn;
    std::promise<Status> done;
  };
  using Item = std::variant<FrameRecord, InputRecord, EventRecord, SyncOp*>;

  // Per-session counts of the frames inserted in the open transaction.
  struct FrameCounts {
    int64_t session = 0;
    int64_t frames = 0;
    int64_t last_tick = -1;
  };
  // The batch transaction being written.
  struct Transaction {
    bool open = false;
    bool failed = false;  // it failed: drop records up to the next commit point
    int64_t frames = 0, inputs = 0, events = 0;  // rows inserted so far
    std::vector<FrameCounts> sessions{};
    std::vector<int64_t> assembled{};  // sessions with a kAssembledKind event inserted
  };

  Writer(Connection db, const DatabaseOptions& options);
  Status PrepareStatements();

  bool Push(Item item, size_t bytes, int64_t WriterStats::*rejected);
  Status Call(std::function<Status()> fn);

  // The rest runs on the writer thread.
  void Run();
  void Write(std::vector<Item>& items);
  template <typename Record>
  void Insert(const Record& record);
  Status InsertRow(const FrameRecord& frame);
  Status InsertRow(const InputRecord& input);
  Status InsertRow(const EventRecord& event);
  Status CommitOpenTransaction();
  void Commit();  // ends the batch transaction, whatever its state
  void FailTransaction(Status error);
  void NoteError(Status error);
  Status SyncError(Status error);
  // Moves the counters of what was handled since the last call into stats_.
  void Publish();
  void LogErrors(bool force);
  // OK if rc (a Binds() result) is SQLITE_OK; otherwise clears the bindings and names `what`.
  Status BindOrReset(sqlite3_stmt* stmt, int rc, std::string_view what);
  Status Step(sqlite3_stmt* stmt, std::string_view what);

  const Connection db_;
  const std::string path_;
  const size_t max_queued_bytes_;
  const size_t wake_bytes_;  // queued bytes that start a batch before the interval ends
  const std::chrono::milliseconds interval_;

  // Writer thread only.
  Statement begin_, commit_, rollback_, insert_frame_, insert_input_, insert_event_, update_counts_,
      update_mates_, create_session_, finish_session_, upsert_assembly_;
  Transaction txn_;
  WriterStats delta_;         // not yet in stats_
  size_t handled_bytes_ = 0;  // queue bytes of the records handled since the last Publish
  Status unreported_;         // first asynchronous write error since the last Flush
  int64_t unlogged_errors_ = 0, unlogged_dropped_ = 0;
  Status first_unlogged_;
  std::chrono::steady_clock::time_point next_log_;

  mutable std::mutex mu_;
  std::condition_variable wake_cv_;
  std::vector<Item> queue_;   // guarded by mu_
  size_t waiting_bytes_ = 0;  // guarded by mu_: bytes in queue_
  bool wake_ = false;         // guarded by mu_: start a batch now
  bool stop_ = false;         // guarded by mu_
  WriterStats stats_;         // guarded by mu_; queued_bytes includes the batch being written

  std::thread thread_;  // last: starts after everything above is constructed
};

}  // namespace democap::storage::internal
