// PgDatabase's audit rows and session deletion (issue 15 item 3), as audit.cc for SQLite.
#include <limits>

#include "server/common/clock.h"
#include "storage/pg_database.h"
#include "storage/pg_writer.h"

namespace democap::storage {

using internal::PgBytes;
using internal::PgExec;
using internal::PgInt64;
using internal::PgParams;

Status PgDatabase::AddAudit(AuditRecord r) {
  if (!writer_) return ReadOnly("AddAudit");
  if (r.time_us == 0) r.time_us = WallNowUs();
  return writer_->Call([&](PGconn* conn) -> Status {
    return PgExec(conn, path() + ": add audit",
                  "INSERT INTO audit (time_us, principal, peer, action, session, detail) "
                  "VALUES ($1, $2, $3, $4, $5, $6)",
                  PgParams()
                      .Int64(r.time_us)
                      .Text(r.principal)
                      .Text(r.peer)
                      .Text(r.action)
                      .Int64(r.session)
                      .Text(r.detail))
        .status();
  });
}

Result<std::vector<AuditRecord>> PgDatabase::ListAudit(int64_t session, int limit,
                                                       int64_t before_id) {
  if (limit < 1 || limit > 10000)
    return InvalidArgument("limit: " + std::to_string(limit) + " outside [1, 10000]");
  std::vector<AuditRecord> out;
  DEMOCAP_RETURN_IF_ERROR(
      Stream("list audit",
             "SELECT id, time_us, principal, peer, action, session, detail FROM audit "
             "WHERE id < $1 AND ($2 = 0 OR session = $2) ORDER BY id DESC LIMIT $3",
             PgParams()
                 .Int64(before_id > 0 ? before_id : std::numeric_limits<int64_t>::max())
                 .Int64(session)
                 .Int64(limit),
             [&](const PGresult* res, int row) {
               AuditRecord& a = out.emplace_back();
               a.id = PgInt64(res, row, 0);
               a.time_us = PgInt64(res, row, 1);
               a.principal = PgBytes(res, row, 2);
               a.peer = PgBytes(res, row, 3);
               a.action = PgBytes(res, row, 4);
               a.session = PgInt64(res, row, 5);
               a.detail = PgBytes(res, row, 6);
               return true;
             }));
  return out;
}

Result<DeleteReport> PgDatabase::DeleteSession(int64_t id, int64_t deleted_us) {
  if (!writer_) return ReadOnly("DeleteSession");
  DeleteReport report{.reclaim = "delete"};
  Status st = writer_->Call([&](PGconn* conn) -> Status {
    const std::string what = path() + ": session " + std::to_string(id);
    const auto size = [&]() -> Result<int64_t> {
      auto r = PgExec(conn, what, "SELECT pg_database_size(current_database())");
      if (!r.ok()) return r.status();
      return PgInt64(r->get(), 0, 0);
    };
    DEMOCAP_RETURN_IF_ERROR(internal::PgExecScript(conn, what, "BEGIN"));
    // FOR UPDATE: a concurrent DeleteSession from another server waits, then sees deleted_us.
    auto found = PgExec(conn, what,
                        "SELECT status, deleted_us FROM sessions WHERE id = $1 "
                        "FOR UPDATE",
                        PgParams().Int64(id));
    Status error;
    if (!found.ok()) {
      error = found.status();
    } else if (PQntuples(found->get()) == 0) {
      error = NotFound(what + ": not found");
    } else if (PgBytes(found->get(), 0, 0) == "live") {
      error = FailedPrecondition(what + ": is live; end it first");
    } else if (PgInt64(found->get(), 0, 1) != 0) {
      error = FailedPrecondition(what + ": already deleted");
    }
    if (error.ok()) {
      auto before = size();
      if (before.ok()) report.file_bytes_before = *before;
      int64_t* counts[] = {&report.frames, &report.inputs, &report.events};
      const char* tables[] = {"frames", "inputs", "events"};
      for (int i = 0; i < 3 && error.ok(); ++i) {
        auto deleted =
            PgExec(conn, what, std::string("DELETE FROM ") + tables[i] + " WHERE session = $1",
                   PgParams().Int64(id));
        if (!deleted.ok())
          error = deleted.status();
        else
          *counts[i] = std::atoll(PQcmdTuples(deleted->get()));
      }
    }
    if (error.ok()) {
      error = PgExec(conn, what,
                     "UPDATE sessions SET frame_count = 0, last_tick = -1, deleted_us = $2 "
                     "WHERE id = $1",
                     PgParams().Int64(id).Int64(deleted_us))
                  .status();
    }
    if (!error.ok()) {
      (void)internal::PgExecScript(conn, what, "ROLLBACK");
      return error;
    }
    DEMOCAP_RETURN_IF_ERROR(internal::PgExecScript(conn, what, "COMMIT"));
    // The rows' space is reused by later inserts once autovacuum has passed; the file shrinks
    // only when a whole frames partition is dropped (docs/storage.md, "Retention").
    auto after = size();
    if (after.ok()) report.file_bytes_after = *after;
    return Status::Ok();
  });
  if (!st.ok()) return st;
  return report;
}

}  // namespace democap::storage
