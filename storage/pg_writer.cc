#include "storage/pg_writer.h"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

namespace democap::storage::internal {
namespace {

// As in writer.cc: the batching is the same on both backends.
constexpr size_t kRecordOverhead = 128;
constexpr size_t kWakeBytes = 4 << 20;
constexpr auto kLogInterval = std::chrono::seconds(1);

// Staging tables of the slow path, one per connection (temporary), emptied by each commit.
constexpr const char* kStaging =
    "CREATE TEMP TABLE IF NOT EXISTS frames_in (seq bigint, session bigint, tick bigint, "
    "time_us bigint, data bytea) ON COMMIT DELETE ROWS;"
    "CREATE TEMP TABLE IF NOT EXISTS inputs_in (seq bigint, session bigint, tick bigint, "
    "sequence bigint, side integer, applied boolean, received_us bigint, data bytea) "
    "ON COMMIT DELETE ROWS;"
    "CREATE TEMP TABLE IF NOT EXISTS events_in (seq bigint, session bigint, tick bigint, "
    "kind integer, data bytea, time_us bigint, mate text) ON COMMIT DELETE ROWS";

// The slow paths: the rows of a known session, in the order they were enqueued; a duplicate
// (session, tick) keeps the first frame.
constexpr const char* kStageFrames =
    "WITH ins AS (INSERT INTO frames (session, tick, time_us, data) "
    "SELECT f.session, f.tick, f.time_us, f.data FROM frames_in f "
    "WHERE EXISTS (SELECT 1 FROM sessions s WHERE s.id = f.session) ORDER BY f.seq "
    "ON CONFLICT DO NOTHING RETURNING session, tick) "
    "SELECT session, count(*), max(tick) FROM ins GROUP BY session";
constexpr const char* kStageInputs =
    "WITH ins AS (INSERT INTO inputs (session, tick, sequence, side, applied, received_us, data) "
    "SELECT i.session, i.tick, i.sequence, i.side, i.applied, i.received_us, i.data "
    "FROM inputs_in i WHERE EXISTS (SELECT 1 FROM sessions s WHERE s.id = i.session) "
    "ORDER BY i.seq RETURNING 1) SELECT count(*) FROM ins";
constexpr const char* kStageEvents =
    "WITH ins AS (INSERT INTO events (session, tick, kind, data, time_us, mate) "
    "SELECT e.session, e.tick, e.kind, e.data, e.time_us, e.mate "
    "FROM events_in e WHERE EXISTS (SELECT 1 FROM sessions s WHERE s.id = e.session) "
    "ORDER BY e.seq RETURNING 1) SELECT count(*) FROM ins";

template <typename Record>
size_t Cost(const Record& record) {
  return record.data.size() + kRecordOverhead;
}

void Encode(PgCopyBuffer& b, const FrameRecord& f) {
  b.Int64(f.session_id);
  b.Int64(f.tick);
  b.Int64(f.time_us);
  b.Bytes(f.data);
}
void Encode(PgCopyBuffer& b, const InputRecord& in) {
  b.Int64(in.session_id);
  b.Int64(in.tick);
  b.Int64(static_cast<int64_t>(in.sequence));  // the same bits, as in SQLite
  b.Int32(in.side);
  b.Bool(in.applied);
  b.Int64(in.received_us);
  b.Bytes(in.data);
}
void Encode(PgCopyBuffer& b, const EventRecord& e) {
  b.Int64(e.session_id);
  b.Int64(e.tick);
  b.Int32(e.kind);
  b.Bytes(e.data);
  b.Int64(e.time_us);
  b.Bytes(e.mate);
}

// COPYs `rows` straight into `table` in a savepoint; on an integrity error rolls back to it
// and returns that error.
template <typename Record>
Status CopyDirect(PGconn* conn, const std::string& where, const std::vector<Record>& rows,
                  const std::string& table, const std::string& columns, int16_t fields) {
  PgCopyBuffer direct;
  for (const Record& r : rows) {
    direct.Row(fields);
    Encode(direct, r);
  }
  direct.Finish();
  DEMOCAP_RETURN_IF_ERROR(PgExecScript(conn, where, "SAVEPOINT copy_rows"));
  Status copied = PgCopy(conn, where,
                         "COPY " + table + " (" + columns + ") FROM STDIN (FORMAT binary)", direct);
  if (copied.ok()) return PgExecScript(conn, where, "RELEASE SAVEPOINT copy_rows");
  if (copied.code() != Code::kInvalidArgument) return copied;
  DEMOCAP_RETURN_IF_ERROR(PgExecScript(conn, where, "ROLLBACK TO SAVEPOINT copy_rows"));
  return copied;
}

// COPYs `rows` into `table` (columns `columns`, `fields` of them); if a row fails a constraint
// (or !try_direct: the caller knows one would, and set *refused), COPYs them, numbered, into
// `table`_in for `stage_sql`, whose result it returns in *staged. Other errors doom the
// transaction.
template <typename Record>
Status CopyRows(PGconn* conn, const std::string& where, const std::vector<Record>& rows,
                const std::string& table, const std::string& columns, int16_t fields,
                const char* stage_sql, PgResult* staged, Status* refused, bool try_direct = true) {
  if (try_direct) {
    Status copied = CopyDirect(conn, where, rows, table, columns, fields);
    if (copied.ok() || copied.code() != Code::kInvalidArgument) return copied;
    *refused = std::move(copied);
  }
  PgCopyBuffer numbered;
  int64_t seq = 0;
  for (const Record& r : rows) {
    numbered.Row(static_cast<int16_t>(fields + 1));
    numbered.Int64(seq++);
    Encode(numbered, r);
  }
  numbered.Finish();
  DEMOCAP_RETURN_IF_ERROR(
      PgCopy(conn, where, "COPY " + table + "_in (seq, " + columns + ") FROM STDIN (FORMAT binary)",
             numbered));
  auto result = PgExec(conn, where, stage_sql);
  if (!result.ok()) return result.status();
  *staged = std::move(result).value();
  return Status::Ok();
}

// Whether every session `frames` names is in the sessions table (frames has no foreign key).
Result<bool> AllSessionsExist(PGconn* conn, const std::string& where,
                              const std::vector<FrameRecord>& frames) {
  std::vector<int64_t> ids;
  for (const FrameRecord& f : frames) {
    if (std::find(ids.begin(), ids.end(), f.session_id) == ids.end()) ids.push_back(f.session_id);
  }
  std::string list;
  for (size_t i = 0; i < ids.size(); ++i) list += (i ? "," : "") + std::to_string(ids[i]);
  auto found = PgExec(conn, where,
                      "SELECT count(*) FROM sessions WHERE id = ANY('{" + list + "}'::bigint[])");
  if (!found.ok()) return found.status();
  return PgInt64(found->get(), 0, 0) == static_cast<int64_t>(ids.size());
}

}  // namespace

PgWriter::PgWriter(PgConn conn, std::string where, const DatabaseOptions& options)
    : conn_(std::move(conn)),
      where_(std::move(where)),
      max_queued_bytes_(options.max_queued_bytes),
      wake_bytes_(std::min(kWakeBytes, options.max_queued_bytes / 4)),
      interval_(options.batch_interval_ms),
      synchronous_normal_(options.synchronous_normal) {}

std::unique_ptr<PgWriter> PgWriter::Start(PgConn conn, std::string where,
                                          const DatabaseOptions& options) {
  std::unique_ptr<PgWriter> writer(new PgWriter(std::move(conn), std::move(where), options));
  writer->thread_ = std::thread(&PgWriter::Run, writer.get());
  pthread_setname_np(writer->thread_.native_handle(), "democap-writer");
  return writer;
}

PgWriter::~PgWriter() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  wake_cv_.notify_one();
  thread_.join();
  if (unlogged_errors_ > 0) LogErrors(/*force=*/true);
}

bool PgWriter::Enqueue(FrameRecord frame) {
  const size_t bytes = Cost(frame);
  return Push(std::move(frame), bytes, &WriterStats::frames_rejected);
}
bool PgWriter::Enqueue(InputRecord input) {
  const size_t bytes = Cost(input);
  return Push(std::move(input), bytes, &WriterStats::inputs_rejected);
}
bool PgWriter::Enqueue(EventRecord event) {
  const size_t bytes = Cost(event);
  return Push(std::move(event), bytes, &WriterStats::events_rejected);
}

bool PgWriter::Push(Item item, size_t bytes, int64_t WriterStats::*rejected) {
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

Status PgWriter::Call(std::function<Status(PGconn*)> fn, bool count_errors) {
  SyncOp op{std::move(fn), {}, count_errors};
  std::future<Status> done = op.done.get_future();
  {
    std::lock_guard lock(mu_);
    queue_.emplace_back(std::in_place_type<SyncOp*>, &op);
    wake_ = true;
  }
  wake_cv_.notify_one();
  return done.get();
}

Status PgWriter::Flush() {
  return Call([this](PGconn*) { return std::exchange(unreported_, Status()); },
              /*count_errors=*/false);
}

WriterStats PgWriter::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

void PgWriter::Run() {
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

void PgWriter::Write(std::vector<Item>& items) {
  for (Item& item : items) {
    if (SyncOp** op = std::get_if<SyncOp*>(&item)) {
      Commit();
      Reconnect();
      Status status = (*op)->fn(conn_.get());
      if ((*op)->count_errors && !status.ok() && status.code() != Code::kNotFound &&
          status.code() != Code::kFailedPrecondition) {
        spdlog::error("storage {}: {}", where_, status.ToString());
        ++delta_.write_errors;
      }
      Publish();
      (*op)->done.set_value(std::move(status));
    } else if (auto* frame = std::get_if<FrameRecord>(&item)) {
      handled_bytes_ += Cost(*frame);
      frames_.push_back(std::move(*frame));
    } else if (auto* input = std::get_if<InputRecord>(&item)) {
      handled_bytes_ += Cost(*input);
      inputs_.push_back(std::move(*input));
    } else {
      auto& event = std::get<EventRecord>(item);
      handled_bytes_ += Cost(event);
      events_.push_back(std::move(event));
    }
  }
  Commit();
  Publish();
}

void PgWriter::Commit() {
  const int64_t total = static_cast<int64_t>(frames_.size() + inputs_.size() + events_.size());
  if (total == 0) return;
  counts_.clear();
  inserted_frames_ = inserted_inputs_ = inserted_events_ = batch_dropped_ = 0;
  Status written = WriteBatch();
  if (written.ok()) {
    delta_.frames_written += inserted_frames_;
    delta_.inputs_written += inserted_inputs_;
    delta_.events_written += inserted_events_;
    ++delta_.batches;
  } else {
    PgResult r(PQexec(conn_.get(), "ROLLBACK"));
    // The rows refused alone were counted already; the rest of the batch is dropped now.
    delta_.records_dropped += total - batch_dropped_;
    NoteError(std::move(written), 0);
    ++delta_.write_errors;
  }
  frames_.clear();
  inputs_.clear();
  events_.clear();
}

Status PgWriter::WriteBatch() {
  PGconn* conn = conn_.get();
  Reconnect();
  if (PQstatus(conn) != CONNECTION_OK) return PgError(conn, nullptr, where_, "reconnect");
  if (Status begun = PgExecScript(conn, where_, "BEGIN"); !begun.ok()) {
    // A connection broken since the last batch shows only when used: once more on a new one.
    Reconnect();
    DEMOCAP_RETURN_IF_ERROR(PgExecScript(conn, where_, "BEGIN"));
  }
  DEMOCAP_RETURN_IF_ERROR(PgExecScript(conn, where_, kStaging));
  Status frames = WriteFrames(), inputs, events;
  if (frames.ok()) inputs = WriteInputs();
  if (frames.ok() && inputs.ok()) events = WriteEvents();
  if (!frames.ok()) return frames;
  if (!inputs.ok()) return inputs;
  if (!events.ok()) return events;
  if (!counts_.empty()) {
    // One statement for every session of the batch (integers only, written as a VALUES list).
    std::string values;
    for (const FrameCounts& c : counts_) {
      values += (values.empty() ? "(" : ", (") + std::to_string(c.session) + ", " +
                std::to_string(c.frames) + ", " + std::to_string(c.last_tick) + ")";
    }
    auto updated = PgExec(conn, where_,
                          "UPDATE sessions s SET frame_count = s.frame_count + v.n, "
                          "last_tick = greatest(s.last_tick, v.m) FROM (VALUES " +
                              values + ") AS v (id, n, m) WHERE s.id = v.id");
    if (!updated.ok()) return updated.status();
  }
  std::vector<int64_t> assembled;
  for (const EventRecord& e : events_) {
    if (e.kind == kAssembledKind &&
        std::find(assembled.begin(), assembled.end(), e.session_id) == assembled.end())
      assembled.push_back(e.session_id);
  }
  for (const int64_t session : assembled) {
    // Distinct mates, not events (as in writer.cc); reads events_session_kind.
    auto updated = PgExec(conn, where_,
                          "UPDATE sessions SET mates_assembled = (SELECT count(DISTINCT mate) "
                          "FROM events WHERE session = $1 AND kind = $2 AND mate <> '') "
                          "WHERE id = $1",
                          PgParams().Int64(session).Int32(kAssembledKind));
    if (!updated.ok()) return updated.status();
  }
  return PgExecScript(conn, where_, "COMMIT");
}

void PgWriter::Reconnect() {
  // The server restarted, or the network was cut: a new session, set up as Open set it.
  if (PQstatus(conn_.get()) == CONNECTION_OK) return;
  PQreset(conn_.get());
  if (PQstatus(conn_.get()) == CONNECTION_OK) {
    (void)PgExecScript(
        conn_.get(), where_,
        synchronous_normal_ ? "SET synchronous_commit = off" : "SET synchronous_commit = on");
  }
}

Status PgWriter::WriteFrames() {
  if (frames_.empty()) return Status::Ok();
  PgResult staged;
  Status refused;
  auto known = AllSessionsExist(conn_.get(), where_, frames_);
  if (!known.ok()) return known.status();
  if (!*known) refused = InvalidArgument("a frame of no such session");
  DEMOCAP_RETURN_IF_ERROR(CopyRows(conn_.get(), where_, frames_, "frames",
                                   "session, tick, time_us, data", 4, kStageFrames, &staged,
                                   &refused, /*try_direct=*/*known));
  if (!staged) {
    for (const FrameRecord& f : frames_) {
      auto it = std::find_if(counts_.begin(), counts_.end(),
                             [&](const FrameCounts& c) { return c.session == f.session_id; });
      if (it == counts_.end()) it = counts_.insert(it, {.session = f.session_id});
      ++it->frames;
      it->last_tick = std::max(it->last_tick, f.tick);
    }
    inserted_frames_ = static_cast<int64_t>(frames_.size());
    return Status::Ok();
  }
  for (int row = 0; row < PQntuples(staged.get()); ++row) {
    const FrameCounts c{PgInt64(staged.get(), row, 0), PgInt64(staged.get(), row, 1),
                        PgInt64(staged.get(), row, 2)};
    counts_.push_back(c);
    inserted_frames_ += c.frames;
  }
  const int64_t dropped = static_cast<int64_t>(frames_.size()) - inserted_frames_;
  NoteError(InvalidArgument(where_ + ": insert frames: " + std::to_string(dropped) + " of " +
                            std::to_string(frames_.size()) +
                            " refused (a duplicate (session, tick) or no such session); first: " +
                            refused.message()),
            dropped);
  return Status::Ok();
}

Status PgWriter::WriteInputs() {
  if (inputs_.empty()) return Status::Ok();
  PgResult staged;
  Status refused;
  DEMOCAP_RETURN_IF_ERROR(CopyRows(conn_.get(), where_, inputs_, "inputs",
                                   "session, tick, sequence, side, applied, received_us, data", 7,
                                   kStageInputs, &staged, &refused));
  inserted_inputs_ = staged ? PgInt64(staged.get(), 0, 0) : static_cast<int64_t>(inputs_.size());
  const int64_t dropped = static_cast<int64_t>(inputs_.size()) - inserted_inputs_;
  if (dropped > 0) {
    NoteError(InvalidArgument(where_ + ": insert inputs: " + std::to_string(dropped) +
                              " refused (no such session); first: " + refused.message()),
              dropped);
  }
  return Status::Ok();
}

Status PgWriter::WriteEvents() {
  if (events_.empty()) return Status::Ok();
  PgResult staged;
  Status refused;
  DEMOCAP_RETURN_IF_ERROR(CopyRows(conn_.get(), where_, events_, "events",
                                   "session, tick, kind, data, time_us, mate", 6, kStageEvents,
                                   &staged, &refused));
  inserted_events_ = staged ? PgInt64(staged.get(), 0, 0) : static_cast<int64_t>(events_.size());
  const int64_t dropped = static_cast<int64_t>(events_.size()) - inserted_events_;
  if (dropped > 0) {
    NoteError(InvalidArgument(where_ + ": insert events: " + std::to_string(dropped) +
                              " refused (no such session); first: " + refused.message()),
              dropped);
  }
  return Status::Ok();
}

void PgWriter::NoteError(Status error, int64_t count) {
  delta_.write_errors += count;
  delta_.records_dropped += count;
  batch_dropped_ += count;
  ++unlogged_errors_;
  if (first_unlogged_.ok()) first_unlogged_ = error;
  if (unreported_.ok()) unreported_ = std::move(error);
}

void PgWriter::Publish() {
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

void PgWriter::LogErrors(bool force) {
  const auto now = std::chrono::steady_clock::now();
  if (!force && now < next_log_) return;
  spdlog::error("storage {}: {} write error(s), {} record(s) dropped; first: {}", where_,
                unlogged_errors_, unlogged_dropped_, first_unlogged_.ToString());
  unlogged_errors_ = unlogged_dropped_ = 0;
  first_unlogged_ = Status();
  next_log_ = now + kLogInterval;
}

}  // namespace democap::storage::internal
