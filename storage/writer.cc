#include "storage/writer.h"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

#include "server/common/clock.h"
#include "storage/schema.h"

namespace democap::storage::internal {
namespace {

// Charged per record on top of its blob: the queue slot and the heap block of the blob.
constexpr size_t kRecordOverhead = 128;
// A batch starts early once this much waits (or a quarter of a smaller queue bound): big
// enough that commits stay rare, small enough that a burst does not become one huge commit.
constexpr size_t kWakeBytes = 4 << 20;
// Write errors are logged at most this often; the line counts what happened since the last.
constexpr auto kLogInterval = std::chrono::seconds(1);

constexpr const char* kInsertFrame =
    "INSERT INTO frames (session, tick, time_us, data) VALUES (?1, ?2, ?3, ?4)";
constexpr const char* kInsertInput =
    "INSERT INTO inputs (session, tick, sequence, side, applied, received_us, data) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)";
constexpr const char* kInsertEvent =
    "INSERT INTO events (session, tick, kind, data, time_us, mate) VALUES (?1, ?2, ?3, ?4, ?5, ?6)";
constexpr const char* kUpdateCounts =
    "UPDATE sessions SET frame_count = frame_count + ?2, last_tick = max(last_tick, ?3) "
    "WHERE id = ?1";
// Distinct mates, not events: a count that cannot pass mates_total. Reads events_session_kind.
constexpr const char* kUpdateMates =
    "UPDATE sessions SET mates_assembled = (SELECT count(DISTINCT mate) FROM events "
    "WHERE session = ?1 AND kind = ?2 AND mate != '') WHERE id = ?1";
constexpr const char* kCreateSession =
    "INSERT INTO sessions (assembly, name, operator, status, created_us, settings, "
    "resimulated_from, robot_run_of, workcell, assembly_hash, server_version, mates_total) "
    "VALUES (?1, ?2, ?3, 'live', ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)";
constexpr const char* kFinishSession =
    "UPDATE sessions SET status = ?2, ended_us = ?3, stats = ?4 WHERE id = ?1";
constexpr const char* kUpsertAssembly =
    "INSERT INTO assemblies (name, spec, content_hash, updated_us) VALUES (?1, ?2, ?3, ?4) "
    "ON CONFLICT (name) DO UPDATE SET spec = excluded.spec, "
    "content_hash = excluded.content_hash, updated_us = excluded.updated_us";

template <typename Record>
size_t Cost(const Record& record) {
  return record.data.size() + kRecordOverhead;
}

// Each returns the first failed bind's code (a blob past SQLITE_LIMIT_LENGTH: SQLITE_TOOBIG).
int Bind(sqlite3_stmt* stmt, const FrameRecord& f) {
  return Binds({sqlite3_bind_int64(stmt, 1, f.session_id), sqlite3_bind_int64(stmt, 2, f.tick),
                sqlite3_bind_int64(stmt, 3, f.time_us), BindBlob(stmt, 4, f.data)});
}

int Bind(sqlite3_stmt* stmt, const InputRecord& in) {
  return Binds({sqlite3_bind_int64(stmt, 1, in.session_id), sqlite3_bind_int64(stmt, 2, in.tick),
                // Stored as the int64 with the same bits; read back with the inverse cast.
                sqlite3_bind_int64(stmt, 3, static_cast<int64_t>(in.sequence)),
                sqlite3_bind_int(stmt, 4, in.side), sqlite3_bind_int(stmt, 5, in.applied ? 1 : 0),
                sqlite3_bind_int64(stmt, 6, in.received_us), BindBlob(stmt, 7, in.data)});
}

int Bind(sqlite3_stmt* stmt, const EventRecord& e) {
  return Binds({sqlite3_bind_int64(stmt, 1, e.session_id), sqlite3_bind_int64(stmt, 2, e.tick),
                sqlite3_bind_int(stmt, 3, e.kind), BindBlob(stmt, 4, e.data),
                sqlite3_bind_int64(stmt, 5, e.time_us), BindText(stmt, 6, e.mate)});
}

}  // namespace

Writer::Writer(Connection db, const DatabaseOptions& options)
    : db_(std::move(db)),
      path_(sqlite3_db_filename(db_.get(), "main")),
      max_queued_bytes_(options.max_queued_bytes),
      wake_bytes_(std::min(kWakeBytes, options.max_queued_bytes / 4)),
      interval_(options.batch_interval_ms) {}

Result<std::unique_ptr<Writer>> Writer::Start(Connection db, const DatabaseOptions& options) {
  std::unique_ptr<Writer> writer(new Writer(std::move(db), options));
  DEMOCAP_RETURN_IF_ERROR(writer->PrepareStatements());
  writer->thread_ = std::thread(&Writer::Run, writer.get());
  // Named from here rather than by the thread itself, so that the name is set on return.
  pthread_setname_np(writer->thread_.native_handle(), "democap-writer");
  return writer;
}

Status Writer::PrepareStatements() {
  const std::pair<Statement*, const char*> statements[] = {
      {&begin_, "BEGIN IMMEDIATE"},
      {&commit_, "COMMIT"},
      {&rollback_, "ROLLBACK"},
      {&insert_frame_, kInsertFrame},
      {&insert_input_, kInsertInput},
      {&insert_event_, kInsertEvent},
      {&update_counts_, kUpdateCounts},
      {&update_mates_, kUpdateMates},
      {&create_session_, kCreateSession},
      {&finish_session_, kFinishSession},
      {&upsert_assembly_, kUpsertAssembly},
  };
  for (auto& [statement, sql] : statements) {
    auto prepared = Prepare(db_.get(), sql);
    if (!prepared.ok()) return prepared.status();
    *statement = std::move(prepared).value();
  }
  return Status::Ok();
}

Writer::~Writer() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  wake_cv_.notify_one();
  thread_.join();
  if (unlogged_errors_ > 0) LogErrors(/*force=*/true);
}

bool Writer::Enqueue(FrameRecord frame) {
  const size_t bytes = Cost(frame);
  return Push(std::move(frame), bytes, &WriterStats::frames_rejected);
}
bool Writer::Enqueue(InputRecord input) {
  const size_t bytes = Cost(input);
  return Push(std::move(input), bytes, &WriterStats::inputs_rejected);
}
bool Writer::Enqueue(EventRecord event) {
  const size_t bytes = Cost(event);
  return Push(std::move(event), bytes, &WriterStats::events_rejected);
}

bool Writer::Push(Item item, size_t bytes, int64_t WriterStats::*rejected) {
  bool wake = false;
  {
    std::lock_guard lock(mu_);
    if (static_cast<size_t>(stats_.queued_bytes) + bytes > max_queued_bytes_) {
      ++(stats_.*rejected);
      return false;
    }
    stats_.queued_bytes += static_cast<int64_t>(bytes);
    waiting_bytes_ += bytes;
    queue_.push_back(std::move(item));
    if (!wake_ && waiting_bytes_ >= wake_bytes_) wake = wake_ = true;
  }
  if (wake) wake_cv_.notify_one();
  return true;
}

Status Writer::Call(std::function<Status()> fn) {
  SyncOp op{std::move(fn), {}};
  std::future<Status> done = op.done.get_future();
  {
    std::lock_guard lock(mu_);
    queue_.emplace_back(std::in_place_type<SyncOp*>, &op);
    wake_ = true;
  }
  wake_cv_.notify_one();
  return done.get();
}

Status Writer::RunOnWriter(std::function<Status(sqlite3* db)> fn) {
  return Call(std::function<Status()>([&] { return fn(db_.get()); }));
}

WriterStats Writer::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

void Writer::Run() {
  std::vector<Item> items;
  auto deadline = std::chrono::steady_clock::now() + interval_;
  std::unique_lock lock(mu_);
  for (;;) {
    wake_cv_.wait_until(lock, deadline, [this] { return wake_ || stop_; });
    const bool stopping = stop_;
    items.swap(queue_);
    waiting_bytes_ = 0;
    wake_ = false;
    lock.unlock();
    if (!items.empty()) Write(items);
    items.clear();
    deadline = std::chrono::steady_clock::now() + interval_;
    lock.lock();
    if (stopping && queue_.empty()) return;
  }
}

void Writer::Write(std::vector<Item>& items) {
  for (Item& item : items) {
    if (SyncOp** op = std::get_if<SyncOp*>(&item)) {
      // What was queued before the call commits first, and its counts are visible in stats()
      // when the caller wakes.
      Commit();
      Status status = (*op)->fn();
      Publish();
      (*op)->done.set_value(std::move(status));
    } else if (const auto* frame = std::get_if<FrameRecord>(&item)) {
      Insert(*frame);
    } else if (const auto* input = std::get_if<InputRecord>(&item)) {
      Insert(*input);
    } else {
      Insert(std::get<EventRecord>(item));
    }
  }
  Commit();
  Publish();
}

template <typename Record>
void Writer::Insert(const Record& record) {
  handled_bytes_ += Cost(record);
  if (txn_.failed) {
    ++delta_.records_dropped;
    return;
  }
  if (!txn_.open) {
    Status begun = Step(begin_.get(), "begin batch");
    if (!begun.ok()) {
      ++delta_.records_dropped;
      return FailTransaction(std::move(begun));
    }
    txn_.open = true;
  }
  Status inserted = InsertRow(record);
  if (inserted.ok()) return;
  ++delta_.records_dropped;
  // A constraint (duplicate tick, unknown session) rejects the row alone; anything else (I/O,
  // full disk) dooms the transaction.
  if (inserted.code() == Code::kInvalidArgument) return NoteError(std::move(inserted));
  FailTransaction(std::move(inserted));
}

Status Writer::InsertRow(const FrameRecord& frame) {
  DEMOCAP_RETURN_IF_ERROR(
      BindOrReset(insert_frame_.get(), Bind(insert_frame_.get(), frame), "insert frame"));
  DEMOCAP_RETURN_IF_ERROR(Step(insert_frame_.get(), "insert frame"));
  ++txn_.frames;
  auto it = std::find_if(txn_.sessions.begin(), txn_.sessions.end(),
                         [&](const FrameCounts& c) { return c.session == frame.session_id; });
  if (it == txn_.sessions.end()) it = txn_.sessions.insert(it, {.session = frame.session_id});
  ++it->frames;
  it->last_tick = std::max(it->last_tick, frame.tick);
  return Status::Ok();
}

Status Writer::InsertRow(const InputRecord& input) {
  DEMOCAP_RETURN_IF_ERROR(
      BindOrReset(insert_input_.get(), Bind(insert_input_.get(), input), "insert input"));
  DEMOCAP_RETURN_IF_ERROR(Step(insert_input_.get(), "insert input"));
  ++txn_.inputs;
  return Status::Ok();
}

Status Writer::InsertRow(const EventRecord& event) {
  DEMOCAP_RETURN_IF_ERROR(
      BindOrReset(insert_event_.get(), Bind(insert_event_.get(), event), "insert event"));
  DEMOCAP_RETURN_IF_ERROR(Step(insert_event_.get(), "insert event"));
  ++txn_.events;
  if (event.kind == kAssembledKind && std::find(txn_.assembled.begin(), txn_.assembled.end(),
                                                event.session_id) == txn_.assembled.end())
    txn_.assembled.push_back(event.session_id);
  return Status::Ok();
}

Status Writer::CommitOpenTransaction() {
  sqlite3_stmt* update = update_counts_.get();
  for (const FrameCounts& counts : txn_.sessions) {
    DEMOCAP_RETURN_IF_ERROR(BindOrReset(update,
                                        Binds({sqlite3_bind_int64(update, 1, counts.session),
                                               sqlite3_bind_int64(update, 2, counts.frames),
                                               sqlite3_bind_int64(update, 3, counts.last_tick)}),
                                        "update frame counts"));
    DEMOCAP_RETURN_IF_ERROR(Step(update, "update frame counts"));
  }
  sqlite3_stmt* mates = update_mates_.get();
  for (const int64_t session : txn_.assembled) {
    DEMOCAP_RETURN_IF_ERROR(BindOrReset(
        mates,
        Binds({sqlite3_bind_int64(mates, 1, session), sqlite3_bind_int(mates, 2, kAssembledKind)}),
        "update mates assembled"));
    DEMOCAP_RETURN_IF_ERROR(Step(mates, "update mates assembled"));
  }
  DEMOCAP_RETURN_IF_ERROR(Step(commit_.get(), "commit batch"));
  delta_.frames_written += txn_.frames;
  delta_.inputs_written += txn_.inputs;
  delta_.events_written += txn_.events;
  ++delta_.batches;
  return Status::Ok();
}

void Writer::Commit() {
  if (txn_.open) {
    Status committed = CommitOpenTransaction();
    if (!committed.ok()) FailTransaction(std::move(committed));
  }
  txn_ = Transaction{};
}

void Writer::FailTransaction(Status error) {
  if (!sqlite3_get_autocommit(db_.get())) (void)Step(rollback_.get(), "rollback batch");
  delta_.records_dropped += txn_.frames + txn_.inputs + txn_.events;
  txn_ = Transaction{.failed = true};
  NoteError(std::move(error));
}

void Writer::NoteError(Status error) {
  ++delta_.write_errors;
  ++unlogged_errors_;
  if (first_unlogged_.ok()) first_unlogged_ = error;
  if (unreported_.ok()) unreported_ = std::move(error);
}

Status Writer::SyncError(Status error) {
  spdlog::error("storage {}: {}", path_, error.ToString());
  ++delta_.write_errors;
  return error;
}

void Writer::Publish() {
  {
    std::lock_guard lock(mu_);
    stats_.frames_written += delta_.frames_written;
    stats_.inputs_written += delta_.inputs_written;
    stats_.events_written += delta_.events_written;
    stats_.batches += delta_.batches;
    stats_.write_errors += delta_.write_errors;
    stats_.records_dropped += delta_.records_dropped;
    stats_.queued_bytes -= static_cast<int64_t>(handled_bytes_);
  }
  unlogged_dropped_ += delta_.records_dropped;
  delta_ = WriterStats{};
  handled_bytes_ = 0;
  if (unlogged_errors_ > 0) LogErrors(/*force=*/false);
}

void Writer::LogErrors(bool force) {
  const auto now = std::chrono::steady_clock::now();
  if (!force && now < next_log_) return;
  spdlog::error("storage {}: {} write error(s), {} record(s) dropped; first: {}", path_,
                unlogged_errors_, unlogged_dropped_, first_unlogged_.ToString());
  unlogged_errors_ = unlogged_dropped_ = 0;
  first_unlogged_ = Status();
  next_log_ = now + kLogInterval;
}

Status Writer::BindOrReset(sqlite3_stmt* stmt, int rc, std::string_view what) {
  if (rc == SQLITE_OK) return Status::Ok();
  sqlite3_clear_bindings(stmt);  // no half-bound statement (nor SQLITE_STATIC pointer) remains
  return BindError(db_.get(), rc, what);
}

Status Writer::Step(sqlite3_stmt* stmt, std::string_view what) {
  const int rc = sqlite3_step(stmt);
  Status status = rc == SQLITE_DONE || rc == SQLITE_ROW ? Status::Ok() : Error(db_.get(), what);
  sqlite3_reset(stmt);
  return status;
}

Result<int64_t> Writer::CreateSession(const NewSession& session) {
  int64_t id = 0;
  Status status = Call([&] {
    sqlite3_stmt* stmt = create_session_.get();
    if (Status bound = BindOrReset(
            stmt,
            Binds({BindText(stmt, 1, session.assembly), BindText(stmt, 2, session.name),
                   BindText(stmt, 3, session.operator_name),
                   sqlite3_bind_int64(stmt, 4, session.created_us),
                   BindBlob(stmt, 5, session.settings), BindText(stmt, 6, session.resimulated_from),
                   BindText(stmt, 7, session.robot_run_of), BindText(stmt, 8, session.workcell),
                   BindText(stmt, 9, session.assembly_hash),
                   BindText(stmt, 10, session.server_version),
                   sqlite3_bind_int64(stmt, 11, session.mates_total)}),
            "create session");
        !bound.ok())
      return SyncError(std::move(bound));
    Status inserted = Step(stmt, "create session");
    if (!inserted.ok()) return SyncError(std::move(inserted));
    id = sqlite3_last_insert_rowid(db_.get());
    return Status::Ok();
  });
  if (!status.ok()) return status;
  return id;
}

Status Writer::FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                             const std::string& stats) {
  return Call([&] {
    sqlite3_stmt* stmt = finish_session_.get();
    if (Status bound =
            BindOrReset(stmt,
                        Binds({sqlite3_bind_int64(stmt, 1, id),
                               sqlite3_bind_text(stmt, 2, StatusText(status), -1, SQLITE_STATIC),
                               sqlite3_bind_int64(stmt, 3, ended_us), BindBlob(stmt, 4, stats)}),
                        "finish session " + std::to_string(id));
        !bound.ok())
      return SyncError(std::move(bound));
    Status updated = Step(stmt, "finish session " + std::to_string(id));
    if (!updated.ok()) return SyncError(std::move(updated));
    if (sqlite3_changes(db_.get()) == 0) {
      return NotFound(path_ + ": session " + std::to_string(id) + ": not found");
    }
    return Status::Ok();
  });
}

Status Writer::UpsertAssembly(const std::string& name, const std::string& spec,
                              const std::string& content_hash) {
  return Call([&] {
    sqlite3_stmt* stmt = upsert_assembly_.get();
    if (Status bound = BindOrReset(
            stmt,
            Binds({BindText(stmt, 1, name), BindBlob(stmt, 2, spec),
                   BindText(stmt, 3, content_hash), sqlite3_bind_int64(stmt, 4, WallNowUs())}),
            "upsert assembly " + name);
        !bound.ok())
      return SyncError(std::move(bound));
    Status upserted = Step(stmt, "upsert assembly " + name);
    return upserted.ok() ? upserted : SyncError(std::move(upserted));
  });
}

Status Writer::Flush() {
  return Call([this] { return std::exchange(unreported_, Status()); });
}

}  // namespace democap::storage::internal
