// Internal to storage/: SqliteDatabase's read side, a pool of query_only connections with
// their prepared statements (one snapshot per call).
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "storage/schema.h"
#include "storage/sqlite.h"

namespace democap::storage {
namespace internal {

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
inline const char* Sql(Query query) {
  switch (query) {
    case kGetSession:
      return "SELECT id, assembly, name, operator, status, created_us, ended_us, frame_count, "
             "last_tick, settings, stats, resimulated_from, robot_run_of, workcell, assembly_hash, "
             "server_version, mates_total, mates_assembled, deleted_us FROM sessions "
             "WHERE id = ?1";
    case kListSessions:
      return "SELECT id, assembly, name, operator, status, created_us, ended_us, frame_count, "
             "last_tick, settings, stats, resimulated_from, robot_run_of, workcell, assembly_hash, "
             "server_version, mates_total, mates_assembled, deleted_us FROM sessions "
             "WHERE id < ?1 AND (?2 IS NULL OR status = ?2) AND (?3 = '' OR assembly = ?3) "
             "AND (?4 = '' OR operator = ?4) AND (?5 = 0 OR created_us > ?5) "
             "AND (?6 = 0 OR created_us < ?6) AND (?8 = '' OR assembly_hash = ?8) "
             "AND (?9 = 0 OR (mates_total > 0 AND mates_assembled = mates_total)) "
             "AND mates_assembled >= ?10 AND frame_count >= ?11 AND (?12 = 0 OR frame_count <= "
             "?12) AND (?13 = 1 OR deleted_us = 0) "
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

inline int64_t UpperBound(int64_t to) { return to < 0 ? std::numeric_limits<int64_t>::max() : to; }

inline bool ReadSessionRow(sqlite3_stmt* stmt, SessionRecord* s) {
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
  s->deleted_us = sqlite3_column_int64(stmt, 18);
  return status && ParseStatusText(status, &s->status);
}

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

}  // namespace democap::storage
