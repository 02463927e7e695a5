// Database's audit rows and session deletion (issue 15 item 3): both run on
// the writer thread, the only writing connection, between two batches.
#include <sys/stat.h>

#include <limits>

#include "server/common/clock.h"
#include "storage/sqlite.h"
#include "storage/sqlite_database.h"
#include "storage/writer.h"

namespace democap::storage {
namespace {

using internal::BindText;
using internal::Error;
using internal::Exec;
using internal::Prepare;

int64_t FileBytes(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<int64_t>(st.st_size) : 0;
}

Result<int64_t> QueryInt64(sqlite3* db, const std::string& sql, int64_t bind) {
  auto stmt = Prepare(db, sql);
  if (!stmt.ok()) return stmt.status();
  sqlite3_bind_int64(stmt->get(), 1, bind);
  const int rc = sqlite3_step(stmt->get());
  if (rc == SQLITE_ROW) return static_cast<int64_t>(sqlite3_column_int64(stmt->get(), 0));
  if (rc == SQLITE_DONE) return int64_t{0};
  return Error(db, sql);
}

Status Rollback(sqlite3* db, Status error) {
  sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
  return error;
}

}  // namespace

Status SqliteDatabase::AddAudit(AuditRecord r) {
  if (r.time_us == 0) r.time_us = WallNowUs();
  return writer_->RunOnWriter([&](sqlite3* db) -> Status {
    auto stmt = Prepare(db,
                        "INSERT INTO audit (time_us, principal, peer, action, session, detail) "
                        "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    if (!stmt.ok()) return stmt.status();
    sqlite3_stmt* s = stmt->get();
    if (const int rc =
            internal::Binds({sqlite3_bind_int64(s, 1, r.time_us), BindText(s, 2, r.principal),
                             BindText(s, 3, r.peer), BindText(s, 4, r.action),
                             sqlite3_bind_int64(s, 5, r.session), BindText(s, 6, r.detail)});
        rc != SQLITE_OK)
      return internal::BindError(db, rc, "add audit");
    if (sqlite3_step(s) != SQLITE_DONE) return Error(db, "add audit");
    return Status::Ok();
  });
}

Result<std::vector<AuditRecord>> SqliteDatabase::ListAudit(int64_t session, int limit,
                                                           int64_t before_id) {
  if (limit < 1 || limit > 10000)
    return InvalidArgument("limit: " + std::to_string(limit) + " outside [1, 10000]");
  std::vector<AuditRecord> out;
  Status st = writer_->RunOnWriter([&](sqlite3* db) -> Status {
    auto stmt = Prepare(db,
                        "SELECT id, time_us, principal, peer, action, session, detail FROM audit "
                        "WHERE id < ?1 AND (?2 = 0 OR session = ?2) ORDER BY id DESC LIMIT ?3");
    if (!stmt.ok()) return stmt.status();
    sqlite3_stmt* s = stmt->get();
    sqlite3_bind_int64(s, 1, before_id > 0 ? before_id : std::numeric_limits<int64_t>::max());
    sqlite3_bind_int64(s, 2, session);
    sqlite3_bind_int(s, 3, limit);
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      AuditRecord& a = out.emplace_back();
      a.id = sqlite3_column_int64(s, 0);
      a.time_us = sqlite3_column_int64(s, 1);
      a.principal = internal::ColumnBytes(s, 2);
      a.peer = internal::ColumnBytes(s, 3);
      a.action = internal::ColumnBytes(s, 4);
      a.session = sqlite3_column_int64(s, 5);
      a.detail = internal::ColumnBytes(s, 6);
    }
    return rc == SQLITE_DONE ? Status::Ok() : Error(db, "list audit");
  });
  if (!st.ok()) return st;
  return out;
}

Result<DeleteReport> SqliteDatabase::DeleteSession(int64_t id, int64_t deleted_us) {
  DeleteReport report;
  Status st = writer_->RunOnWriter([&](sqlite3* db) -> Status {
    const std::string what = path_ + ": session " + std::to_string(id);
    {
      auto stmt = Prepare(db, "SELECT status, deleted_us FROM sessions WHERE id = ?1");
      if (!stmt.ok()) return stmt.status();
      sqlite3_bind_int64(stmt->get(), 1, id);
      const int rc = sqlite3_step(stmt->get());
      if (rc == SQLITE_DONE) return NotFound(what + ": not found");
      if (rc != SQLITE_ROW) return Error(db, "delete session");
      if (internal::ColumnBytes(stmt->get(), 0) == "live")
        return FailedPrecondition(what + ": is live; end it first");
      if (sqlite3_column_int64(stmt->get(), 1) != 0)
        return FailedPrecondition(what + ": already deleted");
    }
    DEMOCAP_RETURN_IF_ERROR(Exec(db, "PRAGMA wal_checkpoint(TRUNCATE)"));
    report.file_bytes_before = FileBytes(path_);
    DEMOCAP_RETURN_IF_ERROR(Exec(db, "BEGIN IMMEDIATE"));
    int64_t* counts[] = {&report.frames, &report.inputs, &report.events};
    const char* tables[] = {"frames", "inputs", "events"};
    for (int i = 0; i < 3; ++i) {
      auto stmt = Prepare(db, std::string("DELETE FROM ") + tables[i] + " WHERE session = ?1");
      if (!stmt.ok()) return Rollback(db, stmt.status());
      sqlite3_bind_int64(stmt->get(), 1, id);
      if (sqlite3_step(stmt->get()) != SQLITE_DONE)
        return Rollback(db, Error(db, std::string("delete ") + tables[i]));
      *counts[i] = sqlite3_changes64(db);
    }
    auto mark = Prepare(db,
                        "UPDATE sessions SET frame_count = 0, last_tick = -1, deleted_us = ?2 "
                        "WHERE id = ?1");
    if (!mark.ok()) return Rollback(db, mark.status());
    sqlite3_bind_int64(mark->get(), 1, id);
    sqlite3_bind_int64(mark->get(), 2, deleted_us);
    if (sqlite3_step(mark->get()) != SQLITE_DONE)
      return Rollback(db, Error(db, "mark session deleted"));
    if (Status c = Exec(db, "COMMIT"); !c.ok()) return Rollback(db, c);
    auto mode = QueryInt64(db, "PRAGMA auto_vacuum", 0);
    if (!mode.ok()) return mode.status();
    // 2: INCREMENTAL. Either way the freed pages leave the file at the checkpoint.
    report.reclaim = *mode == 2 ? "incremental_vacuum" : "VACUUM";
    if (*mode == 2) {
      auto stmt = Prepare(db, "PRAGMA incremental_vacuum");
      if (!stmt.ok()) return stmt.status();
      int rc;
      while ((rc = sqlite3_step(stmt->get())) == SQLITE_ROW) {
      }
      if (rc != SQLITE_DONE) return Error(db, "incremental_vacuum");
    } else {
      DEMOCAP_RETURN_IF_ERROR(Exec(db, "VACUUM"));
    }
    DEMOCAP_RETURN_IF_ERROR(Exec(db, "PRAGMA wal_checkpoint(TRUNCATE)"));
    report.file_bytes_after = FileBytes(path_);
    return Status::Ok();
  });
  if (!st.ok()) return st;
  return report;
}

}  // namespace democap::storage
