#include "storage/sqlite_database.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <limits>
#include <mutex>
#include <utility>

#include "storage/schema.h"
#include "storage/sqlite.h"
#include "storage/sqlite_readers.h"
#include "storage/writer.h"

namespace democap::storage {

using internal::Error;
using internal::Exec;

namespace {

// Set on a new file only. 2 KB frames pack 7 to a 16 KB page against 1 to a 4 KB page (two
// do not fit beside the page header): half the file, a seventh of the page writes, and 2.5x
// the ingest rate measured (docs/storage.md).
constexpr int kPageSize = 16384;
// The WAL is truncated back to this after a checkpoint that found it larger.
constexpr int64_t kJournalSizeLimit = 64 << 20;

}  // namespace

Result<std::unique_ptr<Database>> SqliteDatabase::Open(const std::string& path,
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
  DEMOCAP_RETURN_IF_ERROR(Exec(db, ("PRAGMA page_size=" + std::to_string(kPageSize)).c_str()));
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
  DEMOCAP_RETURN_IF_ERROR(
      Exec(db, ("PRAGMA journal_size_limit=" + std::to_string(kJournalSizeLimit)).c_str()));
  DEMOCAP_RETURN_IF_ERROR(internal::Migrate(db, internal::Migrations()));
  DEMOCAP_RETURN_IF_ERROR(
      Exec(db, "UPDATE sessions SET status = 'interrupted' WHERE status = 'live'"));
  const int interrupted = sqlite3_changes(db);
  if (options.max_file_bytes > 0) {
    // At least one page, or SQLite would read 0 as "no change".
    const int64_t pages = std::max<int64_t>(1, options.max_file_bytes / kPageSize);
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
      new SqliteDatabase(path, interrupted, std::move(writer).value(), std::move(readers)));
}

SqliteDatabase::SqliteDatabase(std::string path, int interrupted_on_open,
                               std::unique_ptr<internal::Writer> writer,
                               std::unique_ptr<internal::ReaderPool> readers)
    : Database(std::move(path), interrupted_on_open),
      writer_(std::move(writer)),
      readers_(std::move(readers)) {}

SqliteDatabase::~SqliteDatabase() = default;

Result<int64_t> SqliteDatabase::CreateSession(const NewSession& session) {
  return writer_->CreateSession(session);
}

Status SqliteDatabase::FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                                     const std::string& stats) {
  if (status == SessionStatus::kLive || !internal::StatusText(status)) {
    return InvalidArgument(path_ + ": session " + std::to_string(id) +
                           ": cannot finish as status " + std::to_string(static_cast<int>(status)));
  }
  return writer_->FinishSession(id, status, ended_us, stats);
}

Status SqliteDatabase::UpsertAssembly(const std::string& name, const std::string& spec,
                                      const std::string& content_hash) {
  return writer_->UpsertAssembly(name, spec, content_hash);
}

Status SqliteDatabase::Flush() { return writer_->Flush(); }

bool SqliteDatabase::EnqueueFrame(FrameRecord frame) { return writer_->Enqueue(std::move(frame)); }
bool SqliteDatabase::EnqueueInput(InputRecord input) { return writer_->Enqueue(std::move(input)); }
bool SqliteDatabase::EnqueueEvent(EventRecord event) { return writer_->Enqueue(std::move(event)); }

WriterStats SqliteDatabase::writer_stats() const { return writer_->stats(); }

Result<SessionRecord> SqliteDatabase::GetSession(int64_t id) {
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

Result<std::vector<SessionRecord>> SqliteDatabase::ListSessions(const SessionFilter& filter) {
  if (filter.limit < 1) {
    return InvalidArgument("SessionFilter.limit: " + std::to_string(filter.limit) + " < 1");
  }
  const char* status = filter.status ? internal::StatusText(*filter.status) : nullptr;
  if (filter.status && !status) {
    return InvalidArgument("SessionFilter.status: unknown value " +
                           std::to_string(static_cast<int>(*filter.status)));
  }
  std::vector<SessionRecord> sessions;
  // A station's own file: none of its sessions came from a station (SessionRecord.station).
  if (!filter.station.empty()) return sessions;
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
             sqlite3_bind_int64(stmt, 12, filter.max_frames),
             sqlite3_bind_int(stmt, 13, filter.include_deleted ? 1 : 0)});
      },
      [&](sqlite3_stmt* row) {
        parsed &= internal::ReadSessionRow(row, &sessions.emplace_back());
        return true;
      }));
  if (!parsed) return Internal(path_ + ": list sessions: a session has an unknown status");
  return sessions;
}

Result<AssemblyRecord> SqliteDatabase::GetAssembly(const std::string& name) {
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

Status SqliteDatabase::ReadFrames(int64_t session, int64_t from_tick, int64_t to_tick,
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

Status SqliteDatabase::ReadFramesByTime(int64_t session, int64_t from_time_us, int64_t to_time_us,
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

Status SqliteDatabase::ReadEvents(int64_t session, const std::vector<int32_t>& kinds,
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

Status SqliteDatabase::QueryEvents(const EventQuery& query,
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

Status SqliteDatabase::ReadInputs(int64_t session, int64_t from_tick, int64_t to_tick,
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
