#include "storage/database.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <limits>
#include <mutex>
#include <utility>

#include "storage/schema.h"
#include "storage/sqlite.h"
#include "storage/writer.h"

namespace democap::storage {
namespace internal {
namespace {

// Set on a new file only. 2 KB frames pack 7 to a 16 KB page against 1 to a 4 KB page (two
// do not fit beside the page header): half the file, a seventh of the page writes, and 2.5x
// the ingest rate measured (docs/storage.md).
constexpr int kPageSize = 16384;
// The WAL is truncated back to this after a checkpoint that found it larger.
constexpr int64_t kJournalSizeLimit = 64 << 20;
// Read connections kept open between calls; more are opened (and then closed) under load.
constexpr size_t kMaxIdleReaders = 4;

enum Query {
  kGetSession,
  kListSessions,
  kGetAssembly,
  kSessionExists,
  kFrames,
  kFramesByTime,
  kEvents,
  kInputs,
  kQueryEvents,
  kNumQueries,
};

// Each ORDER BY is the order of the index the query walks, so no query sorts.
const char* Sql(Query query) {
  switch (query) {
    case kGetSession:
      return "SELECT id, assembly, name, operator, status, created_us, ended_us, frame_count, "
             "last_tick, settings, stats, resimulated_from, robot_run_of, workcell, assembly_hash, "
             "server_version, mates_total, mates_assembled FROM sessions "
             "WHERE id = ?1";
    case kListSessions:
      return "SELECT id, assembly, name, operator, status, created_us, ended_us, frame_count, "
             "last_tick, settings, stats, resimulated_from, robot_run_of, workcell, assembly_hash, "
             "server_version, mates_total, mates_assembled FROM sessions "
             "WHERE id < ?1 AND (?2 IS NULL OR status = ?2) AND (?3 = '' OR assembly = ?3) "
             "AND (?4 = '' OR operator = ?4) AND (?5 = 0 OR created_us > ?5) "
             "AND (?6 = 0 OR created_us < ?6) AND (?8 = '' OR assembly_hash = ?8) "
             "AND (?9 = 0 OR (mates_total > 0 AND mates_assembled = mates_total)) "
             "AND mates_assembled >= ?10 AND frame_count >= ?11 AND (?12 = 0 OR frame_count <= "
             "?12) "
             "ORDER BY id DESC LIMIT ?7";
    case kGetAssembly:
      return "SELECT name, spec, content_hash, updated_us FROM assemblies WHERE name = ?1";
    case kSessionExists:
      return "SELECT 1 FROM sessions WHERE id = ?1";
    case kFrames:
      return "SELECT tick, time_us, data FROM frames "
             "WHERE session = ?1 AND tick BETWEEN ?2 AND ?3 ORDER BY tick";
    case kFramesByTime:
      return "SELECT tick, time_us, data FROM frames "
             "WHERE session = ?1 AND time_us BETWEEN ?2 AND ?3 ORDER BY time_us, id";
    case kEvents:
      return "SELECT tick, kind, data, time_us, mate FROM events WHERE session = ?1 "
             "ORDER BY tick, id";
    case kQueryEvents:
      // ?1: a JSON array of kinds, so that one prepared statement takes any number; the IN
      // over json_each drives events_kind_time, one range per kind, then one sort by id.
      return "SELECT e.id, e.session, e.tick, e.kind, e.data, e.time_us, e.mate FROM events e "
             "WHERE e.kind IN (SELECT value FROM json_each(?1)) AND e.id > ?2 "
             "AND e.time_us > ?3 AND e.time_us < ?4 "
             "AND (?5 = '' OR e.session IN (SELECT id FROM sessions WHERE assembly = ?5)) "
             "ORDER BY e.id LIMIT ?6";
    case kInputs:
      return "SELECT tick, sequence, side, applied, received_us, data FROM inputs "
             "WHERE session = ?1 AND tick BETWEEN ?2 AND ?3 ORDER BY tick, id";
    case kNumQueries:
      break;
  }
  return "";
}

int64_t UpperBound(int64_t to) { return to < 0 ? std::numeric_limits<int64_t>::max() : to; }

bool ReadSessionRow(sqlite3_stmt* stmt, SessionRecord* s) {
  s->id = sqlite3_column_int64(stmt, 0);
  ColumnBytes(stmt, 1, &s->assembly);
  ColumnBytes(stmt, 2, &s->name);
  ColumnBytes(stmt, 3, &s->operator_name);
  const auto* status = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 4));
  s->created_us = sqlite3_column_int64(stmt, 5);
  s->ended_us = sqlite3_column_int64(stmt, 6);
  s->frame_count = sqlite3_column_int64(stmt, 7);
  s->last_tick = sqlite3_column_int64(stmt, 8);
  ColumnBytes(stmt, 9, &s->settings);
  ColumnBytes(stmt, 10, &s->stats);
  ColumnBytes(stmt, 11, &s->resimulated_from);
  ColumnBytes(stmt, 12, &s->robot_run_of);
  ColumnBytes(stmt, 13, &s->workcell);
  ColumnBytes(stmt, 14, &s->assembly_hash);
  ColumnBytes(stmt, 15, &s->server_version);
  s->mates_total = sqlite3_column_int64(stmt, 16);
  s->mates_assembled = sqlite3_column_int64(stmt, 17);
  return status && ParseStatusText(status, &s->status);
}

}  // namespace

// A read connection (query_only) and its statements, prepared on first use.
class ReadConnection {
 public:
  explicit ReadConnection(Connection db) : db_(std::move(db)) {}

  sqlite3* db() const { return db_.get(); }

  // Reset when the returned guard goes; bind, then step.
  Result<sqlite3_stmt*> Get(Query query) {
    if (!statements_[query]) {
      auto prepared = Prepare(db_.get(), Sql(query));
      if (!prepared.ok()) return prepared.status();
      statements_[query] = std::move(prepared).value();
    }
    return statements_[query].get();
  }

  // Steps stmt, calling row(stmt) per row until it returns false.
  template <typename RowFn>
  Status ForEachRow(sqlite3_stmt* stmt, std::string_view what, RowFn&& row) {
    for (;;) {
      const int rc = sqlite3_step(stmt);
      if (rc == SQLITE_DONE) return Status::Ok();
      if (rc != SQLITE_ROW) return Error(db_.get(), what);
      if (!row(stmt)) return Status::Ok();
    }
  }

 private:
  const Connection db_;
  std::array<Statement, kNumQueries> statements_;  // finalized before db_ closes
};

class ReaderPool {
 public:
  // Returns its connection to the pool when destroyed.
  class Lease {
   public:
    Lease(ReaderPool* pool, std::unique_ptr<ReadConnection> conn)
        : pool_(pool), conn_(std::move(conn)) {}
    Lease(Lease&&) = default;
    ~Lease() {
      if (conn_) pool_->Release(std::move(conn_));
    }
    ReadConnection* operator->() const { return conn_.get(); }

   private:
    ReaderPool* pool_;
    std::unique_ptr<ReadConnection> conn_;
  };

  explicit ReaderPool(std::string path) : path_(std::move(path)) {}

  // Runs `query` on a pooled connection: bind(stmt) (returning the Binds() of its binds), then
  // row(stmt) for each row until it returns false. All rows come from one snapshot.
  template <typename BindFn, typename RowFn>
  Status Run(Query query, std::string_view what, BindFn&& bind, RowFn&& row) {
    auto conn = Acquire();
    if (!conn.ok()) return conn.status();
    auto stmt = (*conn)->Get(query);
    if (!stmt.ok()) return stmt.status();
    ScopedReset reset(*stmt);
    if (const int rc = bind(*stmt); rc != SQLITE_OK) return BindError((*conn)->db(), rc, what);
    return (*conn)->ForEachRow(*stmt, what, row);
  }

  // Run() over rows of `session`; kNotFound if there was none and the session does not exist.
  template <typename BindFn, typename RowFn>
  Status RunForSession(int64_t session, Query query, std::string_view what, BindFn&& bind,
                       RowFn&& row) {
    bool any = false;
    DEMOCAP_RETURN_IF_ERROR(Run(query, what, bind, [&](sqlite3_stmt* stmt) {
      any = true;
      return row(stmt);
    }));
    if (any) return Status::Ok();
    bool exists = false;
    DEMOCAP_RETURN_IF_ERROR(Run(
        kSessionExists, "find session",
        [&](sqlite3_stmt* stmt) { return sqlite3_bind_int64(stmt, 1, session); },
        [&](sqlite3_stmt*) { return !(exists = true); }));
    if (!exists) return NotFound(path_ + ": session " + std::to_string(session) + ": not found");
    return Status::Ok();
  }

  Result<Lease> Acquire() {
    {
      std::lock_guard lock(mu_);
      if (!idle_.empty()) {
        Lease lease(this, std::move(idle_.back()));
        idle_.pop_back();
        return lease;
      }
    }
    auto db = OpenConnection(path_, /*create=*/false);
    if (!db.ok()) return db.status();
    DEMOCAP_RETURN_IF_ERROR(Exec(db->get(), "PRAGMA query_only=ON"));
    return Lease(this, std::make_unique<ReadConnection>(std::move(db).value()));
  }

 private:
  void Release(std::unique_ptr<ReadConnection> conn) {
    std::lock_guard lock(mu_);
    if (idle_.size() < kMaxIdleReaders) idle_.push_back(std::move(conn));
  }

  const std::string path_;
  std::mutex mu_;
  std::vector<std::unique_ptr<ReadConnection>> idle_;  // guarded by mu_
};

}  // namespace internal

using internal::Error;
using internal::Exec;

Result<std::unique_ptr<Database>> Database::Open(const std::string& path,
                                                 const DatabaseOptions& options) {
  if (options.batch_interval_ms < 1) {
    return InvalidArgument(
        path + ": batch_interval_ms: " + std::to_string(options.batch_interval_ms) + " < 1");
  }
  if (options.max_queued_bytes == 0) return InvalidArgument(path + ": max_queued_bytes: 0");
  if (options.max_file_bytes < 0) {
    return InvalidArgument(path + ": max_file_bytes: " + std::to_string(options.max_file_bytes) +
                           " < 0");
  }
  // Created mode 600 (issue 15): SQLite gives its -wal and -shm files the
  // database file's mode. An existing file keeps its mode.
  if (Status created = internal::CreatePrivateFile(path); !created.ok()) return created;
  auto conn = internal::OpenConnection(path, /*create=*/true);
  if (!conn.ok()) return conn.status();
  sqlite3* db = conn->get();
  DEMOCAP_RETURN_IF_ERROR(
      Exec(db, ("PRAGMA page_size=" + std::to_string(internal::kPageSize)).c_str()));
  // Takes effect only on a file without tables yet: lets DeleteSession give
  // pages back with incremental_vacuum instead of rewriting the file.
  DEMOCAP_RETURN_IF_ERROR(Exec(db, "PRAGMA auto_vacuum=INCREMENTAL"));
  {
    auto stmt = internal::Prepare(db, "PRAGMA journal_mode=WAL");
    if (!stmt.ok()) return stmt.status();
    if (sqlite3_step(stmt->get()) != SQLITE_ROW) return Error(db, "PRAGMA journal_mode=WAL");
    const auto* mode = reinterpret_cast<const char*>(sqlite3_column_text(stmt->get(), 0));
    if (std::string_view(mode ? mode : "") != "wal") {
      return FailedPrecondition(path + ": cannot use WAL, journal_mode stays " +
                                (mode ? mode : "unknown"));
    }
  }
  DEMOCAP_RETURN_IF_ERROR(Exec(
      db, options.synchronous_normal ? "PRAGMA synchronous=NORMAL" : "PRAGMA synchronous=FULL"));
  DEMOCAP_RETURN_IF_ERROR(Exec(
      db, ("PRAGMA journal_size_limit=" + std::to_string(internal::kJournalSizeLimit)).c_str()));
  DEMOCAP_RETURN_IF_ERROR(internal::Migrate(db, internal::Migrations()));
  DEMOCAP_RETURN_IF_ERROR(
      Exec(db, "UPDATE sessions SET status = 'interrupted' WHERE status = 'live'"));
  const int interrupted = sqlite3_changes(db);
  if (options.max_file_bytes > 0) {
    // At least one page, or SQLite would read 0 as "no change".
    const int64_t pages = std::max<int64_t>(1, options.max_file_bytes / internal::kPageSize);
    DEMOCAP_RETURN_IF_ERROR(Exec(db, ("PRAGMA max_page_count=" + std::to_string(pages)).c_str()));
  }

  auto readers = std::make_unique<internal::ReaderPool>(path);
  {
    auto probe = readers->Acquire();  // a reader that cannot open should fail Open, not reads
    if (!probe.ok()) return probe.status();
  }
  auto writer = internal::Writer::Start(std::move(conn).value(), options);
  if (!writer.ok()) return writer.status();
  spdlog::info("storage {}: open, schema version {}, {} live session(s) marked interrupted", path,
               internal::SchemaVersion(), interrupted);
  return std::unique_ptr<Database>(
      new Database(path, interrupted, std::move(writer).value(), std::move(readers)));
}

Database::Database(std::string path, int interrupted_on_open,
                   std::unique_ptr<internal::Writer> writer,
                   std::unique_ptr<internal::ReaderPool> readers)
    : path_(std::move(path)),
      interrupted_on_open_(interrupted_on_open),
      writer_(std::move(writer)),
      readers_(std::move(readers)) {}

Database::~Database() = default;

Result<int64_t> Database::CreateSession(const NewSession& session) {
  return writer_->CreateSession(session);
}

Status Database::FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                               const std::string& stats) {
  if (status == SessionStatus::kLive || !internal::StatusText(status)) {
    return InvalidArgument(path_ + ": session " + std::to_string(id) +
                           ": cannot finish as status " + std::to_string(static_cast<int>(status)));
  }
  return writer_->FinishSession(id, status, ended_us, stats);
}

Status Database::UpsertAssembly(const std::string& name, const std::string& spec,
                                const std::string& content_hash) {
  return writer_->UpsertAssembly(name, spec, content_hash);
}

Status Database::Flush() { return writer_->Flush(); }

bool Database::EnqueueFrame(FrameRecord frame) { return writer_->Enqueue(std::move(frame)); }
bool Database::EnqueueInput(InputRecord input) { return writer_->Enqueue(std::move(input)); }
bool Database::EnqueueEvent(EventRecord event) { return writer_->Enqueue(std::move(event)); }

WriterStats Database::writer_stats() const { return writer_->stats(); }

Result<SessionRecord> Database::GetSession(int64_t id) {
  std::optional<SessionRecord> found;
  bool parsed = false;
  DEMOCAP_RETURN_IF_ERROR(readers_->Run(
      internal::kGetSession, "get session",
      [&](sqlite3_stmt* stmt) { return sqlite3_bind_int64(stmt, 1, id); },
      [&](sqlite3_stmt* row) {
        parsed = internal::ReadSessionRow(row, &found.emplace());
        return false;
      }));
  if (!found) return NotFound(path_ + ": session " + std::to_string(id) + ": not found");
  if (!parsed) return Internal(path_ + ": session " + std::to_string(id) + ": unknown status");
  return *std::move(found);
}

Result<std::vector<SessionRecord>> Database::ListSessions(const SessionFilter& filter) {
  if (filter.limit < 1) {
    return InvalidArgument("SessionFilter.limit: " + std::to_string(filter.limit) + " < 1");
  }
  const char* status = filter.status ? internal::StatusText(*filter.status) : nullptr;
  if (filter.status && !status) {
    return InvalidArgument("SessionFilter.status: unknown value " +
                           std::to_string(static_cast<int>(*filter.status)));
  }
  std::vector<SessionRecord> sessions;
  bool parsed = true;
  DEMOCAP_RETURN_IF_ERROR(readers_->Run(
      internal::kListSessions, "list sessions",
      [&](sqlite3_stmt* stmt) {
        return internal::Binds(
            {sqlite3_bind_int64(
                 stmt, 1,
                 filter.before_id > 0 ? filter.before_id : std::numeric_limits<int64_t>::max()),
             status ? sqlite3_bind_text(stmt, 2, status, -1, SQLITE_STATIC) : SQLITE_OK,
             internal::BindText(stmt, 3, filter.assembly),
             internal::BindText(stmt, 4, filter.operator_name),
             sqlite3_bind_int64(stmt, 5, filter.created_after_us),
             sqlite3_bind_int64(stmt, 6, filter.created_before_us),
             sqlite3_bind_int(stmt, 7, filter.limit),
             internal::BindText(stmt, 8, filter.assembly_hash),
             sqlite3_bind_int(stmt, 9, filter.complete ? 1 : 0),
             sqlite3_bind_int64(stmt, 10, filter.min_mates_assembled),
             sqlite3_bind_int64(stmt, 11, filter.min_frames),
             sqlite3_bind_int64(stmt, 12, filter.max_frames)});
      },
      [&](sqlite3_stmt* row) {
        parsed &= internal::ReadSessionRow(row, &sessions.emplace_back());
        return true;
      }));
  if (!parsed) return Internal(path_ + ": list sessions: a session has an unknown status");
  return sessions;
}

Result<AssemblyRecord> Database::GetAssembly(const std::string& name) {
  std::optional<AssemblyRecord> found;
  DEMOCAP_RETURN_IF_ERROR(readers_->Run(
      internal::kGetAssembly, "get assembly",
      [&](sqlite3_stmt* stmt) { return internal::BindText(stmt, 1, name); },
      [&](sqlite3_stmt* row) {
        found = AssemblyRecord{internal::ColumnBytes(row, 0), internal::ColumnBytes(row, 1),
                               internal::ColumnBytes(row, 2), sqlite3_column_int64(row, 3)};
        return false;
      }));
  if (!found) return NotFound(path_ + ": assembly " + name + ": not found");
  return *std::move(found);
}

Status Database::ReadFrames(int64_t session, int64_t from_tick, int64_t to_tick,
                            const std::function<bool(const FrameRecord&)>& fn) {
  FrameRecord frame{.session_id = session};
  return readers_->RunForSession(
      session, internal::kFrames, "read frames",
      [&](sqlite3_stmt* stmt) {
        return internal::Binds({sqlite3_bind_int64(stmt, 1, session),
                                sqlite3_bind_int64(stmt, 2, from_tick),
                                sqlite3_bind_int64(stmt, 3, internal::UpperBound(to_tick))});
      },
      [&](sqlite3_stmt* row) {
        frame.tick = sqlite3_column_int64(row, 0);
        frame.time_us = sqlite3_column_int64(row, 1);
        internal::ColumnBytes(row, 2, &frame.data);
        return fn(frame);
      });
}

Status Database::ReadFramesByTime(int64_t session, int64_t from_time_us, int64_t to_time_us,
                                  const std::function<bool(const FrameRecord&)>& fn) {
  FrameRecord frame{.session_id = session};
  return readers_->RunForSession(
      session, internal::kFramesByTime, "read frames by time",
      [&](sqlite3_stmt* stmt) {
        return internal::Binds({sqlite3_bind_int64(stmt, 1, session),
                                sqlite3_bind_int64(stmt, 2, from_time_us),
                                sqlite3_bind_int64(stmt, 3, internal::UpperBound(to_time_us))});
      },
      [&](sqlite3_stmt* row) {
        frame.tick = sqlite3_column_int64(row, 0);
        frame.time_us = sqlite3_column_int64(row, 1);
        internal::ColumnBytes(row, 2, &frame.data);
        return fn(frame);
      });
}

Status Database::ReadEvents(int64_t session, const std::vector<int32_t>& kinds,
                            const std::function<bool(const EventRecord&)>& fn) {
  EventRecord event{.session_id = session};
  // Kinds are filtered here rather than by a variable-length IN list, so that the statement
  // stays prepared; a session has few events.
  return readers_->RunForSession(
      session, internal::kEvents, "read events",
      [&](sqlite3_stmt* stmt) { return sqlite3_bind_int64(stmt, 1, session); },
      [&](sqlite3_stmt* row) {
        event.kind = sqlite3_column_int(row, 1);
        if (!kinds.empty() && std::find(kinds.begin(), kinds.end(), event.kind) == kinds.end()) {
          return true;
        }
        event.tick = sqlite3_column_int64(row, 0);
        internal::ColumnBytes(row, 2, &event.data);
        event.time_us = sqlite3_column_int64(row, 3);
        internal::ColumnBytes(row, 4, &event.mate);
        return fn(event);
      });
}

Status Database::QueryEvents(const EventQuery& query,
                             const std::function<bool(const QueriedEvent&)>& fn) {
  if (query.limit < 1) {
    return InvalidArgument("EventQuery.limit: " + std::to_string(query.limit) + " < 1");
  }
  std::string kinds = "[";
  if (query.kinds.empty()) {
    // Every kind a row may hold (democap.v1.EventKind is far below 64), through the same plan.
    for (int k = 0; k < 64; ++k) kinds += (k ? "," : "") + std::to_string(k);
  }
  for (size_t i = 0; i < query.kinds.size(); ++i)
    kinds += (i ? "," : "") + std::to_string(query.kinds[i]);
  kinds += "]";
  QueriedEvent found;
  return readers_->Run(
      internal::kQueryEvents, "query events",
      [&](sqlite3_stmt* stmt) {
        return internal::Binds(
            {internal::BindText(stmt, 1, kinds), sqlite3_bind_int64(stmt, 2, query.after_id),
             sqlite3_bind_int64(
                 stmt, 3,
                 query.after_us > 0 ? query.after_us : std::numeric_limits<int64_t>::min()),
             sqlite3_bind_int64(
                 stmt, 4,
                 query.before_us > 0 ? query.before_us : std::numeric_limits<int64_t>::max()),
             internal::BindText(stmt, 5, query.assembly), sqlite3_bind_int(stmt, 6, query.limit)});
      },
      [&](sqlite3_stmt* row) {
        found.id = sqlite3_column_int64(row, 0);
        found.event.session_id = sqlite3_column_int64(row, 1);
        found.event.tick = sqlite3_column_int64(row, 2);
        found.event.kind = sqlite3_column_int(row, 3);
        internal::ColumnBytes(row, 4, &found.event.data);
        found.event.time_us = sqlite3_column_int64(row, 5);
        internal::ColumnBytes(row, 6, &found.event.mate);
        return fn(found);
      });
}

Status Database::ReadInputs(int64_t session, int64_t from_tick, int64_t to_tick,
                            const std::function<bool(const InputRecord&)>& fn) {
  InputRecord input{.session_id = session};
  return readers_->RunForSession(
      session, internal::kInputs, "read inputs",
      [&](sqlite3_stmt* stmt) {
        return internal::Binds({sqlite3_bind_int64(stmt, 1, session),
                                sqlite3_bind_int64(stmt, 2, from_tick),
                                sqlite3_bind_int64(stmt, 3, internal::UpperBound(to_tick))});
      },
      [&](sqlite3_stmt* row) {
        input.tick = sqlite3_column_int64(row, 0);
        input.sequence = static_cast<uint64_t>(sqlite3_column_int64(row, 1));
        input.side = sqlite3_column_int(row, 2);
        input.applied = sqlite3_column_int(row, 3) != 0;
        input.received_us = sqlite3_column_int64(row, 4);
        internal::ColumnBytes(row, 5, &input.data);
        return fn(input);
      });
}

}  // namespace democap::storage
