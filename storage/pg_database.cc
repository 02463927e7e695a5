#include "storage/pg_database.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <limits>
#include <utility>

#include "server/common/clock.h"
#include "storage/pg_schema.h"
#include "storage/pg_writer.h"
#include "storage/schema.h"

namespace democap::storage {

using internal::PgBytes;
using internal::PgExec;
using internal::PgInt32;
using internal::PgInt64;
using internal::PgParams;

namespace {

// Seconds; long enough for a loaded server, short enough that a wrong URL fails at start.
constexpr int kConnectTimeoutS = 5;
constexpr size_t kMaxIdleReaders = 4;

constexpr const char* kSessionColumns =
    "id, assembly, name, operator, status, created_us, ended_us, frame_count, last_tick, "
    "settings, stats, resimulated_from, robot_run_of, workcell, assembly_hash, server_version, "
    "mates_total, mates_assembled, station, station_session_id, deleted_us";

int64_t UpperBound(int64_t to) { return to < 0 ? std::numeric_limits<int64_t>::max() : to; }

bool ReadSessionRow(const PGresult* r, int row, SessionRecord* s) {
  s->id = PgInt64(r, row, 0);
  PgBytes(r, row, 1, &s->assembly);
  PgBytes(r, row, 2, &s->name);
  PgBytes(r, row, 3, &s->operator_name);
  const std::string_view status = PgBytes(r, row, 4);
  s->created_us = PgInt64(r, row, 5);
  s->ended_us = PgInt64(r, row, 6);
  s->frame_count = PgInt64(r, row, 7);
  s->last_tick = PgInt64(r, row, 8);
  PgBytes(r, row, 9, &s->settings);
  PgBytes(r, row, 10, &s->stats);
  PgBytes(r, row, 11, &s->resimulated_from);
  PgBytes(r, row, 12, &s->robot_run_of);
  PgBytes(r, row, 13, &s->workcell);
  PgBytes(r, row, 14, &s->assembly_hash);
  PgBytes(r, row, 15, &s->server_version);
  s->mates_total = PgInt64(r, row, 16);
  s->mates_assembled = PgInt64(r, row, 17);
  PgBytes(r, row, 18, &s->station);
  s->station_session_id = PgInt64(r, row, 19);
  s->deleted_us = PgInt64(r, row, 20);
  return internal::ParseStatusText(status, &s->status);
}

}  // namespace

class PgDatabase::Lease {
 public:
  Lease(PgDatabase* db, internal::PgConn conn) : db_(db), conn_(std::move(conn)) {}
  Lease(Lease&&) = default;
  ~Lease() {
    if (conn_ && !discard_) db_->Release(std::move(conn_));
  }
  PGconn* get() const { return conn_.get(); }
  bool* discard() { return &discard_; }  // true: close the connection rather than pool it

 private:
  PgDatabase* db_;
  internal::PgConn conn_;
  bool discard_ = false;
};

Result<std::unique_ptr<Database>> PgDatabase::Open(const std::string& url,
                                                   const DatabaseOptions& options) {
  auto redacted = internal::RedactedUrl(url);
  if (!redacted.ok()) return redacted.status();
  const std::string& where = *redacted;
  if (options.batch_interval_ms < 1) {
    return InvalidArgument(
        where + ": batch_interval_ms: " + std::to_string(options.batch_interval_ms) + " < 1");
  }
  if (options.max_queued_bytes == 0) return InvalidArgument(where + ": max_queued_bytes: 0");
  if (options.max_file_bytes != 0) {
    return InvalidArgument(where +
                           ": max_file_bytes: SQLite only (PostgreSQL: a quota of its own)");
  }
  auto conn = internal::PgConnect(url, where, kConnectTimeoutS);
  if (!conn.ok()) return conn.status();
  if (options.read_only) return OpenReadOnly(url, where, conn->get());
  DEMOCAP_RETURN_IF_ERROR(internal::PgMigrate(conn->get(), where));
  // Like SQLite's synchronous=NORMAL: a crash of this process loses nothing committed; a crash
  // of the PostgreSQL server (or the machine) may lose the last commits, never consistency.
  // (PgWriter::Reconnect sets it again on a new session.)
  DEMOCAP_RETURN_IF_ERROR(internal::PgExecScript(
      conn->get(), where,
      options.synchronous_normal ? "SET synchronous_commit = off" : "SET synchronous_commit = on"));
  auto marked = PgExec(conn->get(), where,
                       "UPDATE sessions SET status = 'interrupted' WHERE status = 'live'");
  if (!marked.ok()) return marked.status();
  const int interrupted = std::atoi(PQcmdTuples(marked->get()));
  auto writer = internal::PgWriter::Start(std::move(conn).value(), where, options);
  std::unique_ptr<PgDatabase> db(new PgDatabase(url, where, interrupted, std::move(writer)));
  {
    auto probe = db->Acquire();  // a reader that cannot connect should fail Open, not reads
    if (!probe.ok()) return probe.status();
  }
  spdlog::info(
      "storage {}: open, PostgreSQL schema version {}, {} live session(s) marked "
      "interrupted",
      where, internal::PgMigrations().size(), interrupted);
  return std::unique_ptr<Database>(std::move(db));
}

// A replica or a SELECT-only role: nothing is written, not even the interrupted marks; the
// connection that checked the schema is closed (no writer).
Result<std::unique_ptr<Database>> PgDatabase::OpenReadOnly(const std::string& url,
                                                           const std::string& where, PGconn* conn) {
  DEMOCAP_RETURN_IF_ERROR(internal::PgCheckSchema(conn, where));
  std::unique_ptr<PgDatabase> db(new PgDatabase(url, where, 0, nullptr));
  {
    auto probe = db->Acquire();
    if (!probe.ok()) return probe.status();
  }
  spdlog::info("storage {}: open read-only, PostgreSQL schema version {}", where,
               internal::PgMigrations().size());
  return std::unique_ptr<Database>(std::move(db));
}

Status PgDatabase::ReadOnly(std::string_view what) const {
  return FailedPrecondition(path() + ": " + std::string(what) +
                            ": refused, the database is open read-only (democap-server "
                            "--read-only: an archive replica or a SELECT-only role)");
}

PgDatabase::PgDatabase(std::string url, std::string redacted, int interrupted_on_open,
                       std::unique_ptr<internal::PgWriter> writer)
    : Database(std::move(redacted), interrupted_on_open),
      url_(std::move(url)),
      writer_(std::move(writer)) {}

PgDatabase::~PgDatabase() = default;

Result<PgDatabase::Lease> PgDatabase::Acquire() {
  {
    std::lock_guard lock(mu_);
    while (!idle_.empty()) {
      internal::PgConn conn = std::move(idle_.back());
      idle_.pop_back();
      if (PQstatus(conn.get()) == CONNECTION_OK) return Lease(this, std::move(conn));
    }
  }
  auto conn = internal::PgConnect(url_, path(), kConnectTimeoutS);
  if (!conn.ok()) return conn.status();
  return Lease(this, std::move(conn).value());
}

void PgDatabase::Release(internal::PgConn conn) {
  std::lock_guard lock(mu_);
  if (idle_.size() < kMaxIdleReaders && PQstatus(conn.get()) == CONNECTION_OK)
    idle_.push_back(std::move(conn));
}

Status PgDatabase::Stream(std::string_view what, const std::string& sql, PgParams params,
                          const std::function<bool(const PGresult*, int)>& row) {
  bool any = false;
  const auto counted = [&](const PGresult* r, int i) {
    any = true;
    return row(r, i);
  };
  for (int attempt = 0;; ++attempt) {
    auto conn = Acquire();
    if (!conn.ok()) return conn.status();
    Status st = internal::PgStream(conn->get(), path() + ": " + std::string(what), sql, params,
                                   counted, conn->discard());
    // A pooled connection broken since its last use (a server restart) shows only now: once
    // more on a new one, if no row was delivered yet.
    if (st.ok() || any || attempt > 0 || PQstatus(conn->get()) == CONNECTION_OK) return st;
  }
}

Status PgDatabase::StreamForSession(int64_t session, std::string_view what, const std::string& sql,
                                    PgParams params,
                                    const std::function<bool(const PGresult*, int)>& row) {
  bool any = false;
  DEMOCAP_RETURN_IF_ERROR(Stream(what, sql, std::move(params), [&](const PGresult* r, int i) {
    any = true;
    return row(r, i);
  }));
  if (any) return Status::Ok();
  auto conn = Acquire();
  if (!conn.ok()) return conn.status();
  auto found = PgExec(conn->get(), path(), "SELECT 1 FROM sessions WHERE id = $1",
                      PgParams().Int64(session));
  if (!found.ok()) return found.status();
  if (PQntuples(found->get()) == 0)
    return NotFound(path() + ": session " + std::to_string(session) + ": not found");
  return Status::Ok();
}

Result<int64_t> PgDatabase::CreateSession(const NewSession& s) {
  if (!writer_) return ReadOnly("CreateSession");
  int64_t id = 0;
  Status status = writer_->Call([&](PGconn* conn) -> Status {
    auto inserted =
        PgExec(conn, path(),
               "INSERT INTO sessions (assembly, name, operator, status, created_us, settings, "
               "resimulated_from, robot_run_of, workcell, assembly_hash, server_version, "
               "mates_total) VALUES ($1, $2, $3, 'live', $4, $5, $6, $7, $8, $9, $10, $11) "
               "RETURNING id",
               PgParams()
                   .Text(s.assembly)
                   .Text(s.name)
                   .Text(s.operator_name)
                   .Int64(s.created_us)
                   .Bytes(s.settings)
                   .Text(s.resimulated_from)
                   .Text(s.robot_run_of)
                   .Text(s.workcell)
                   .Text(s.assembly_hash)
                   .Text(s.server_version)
                   .Int64(s.mates_total));
    if (!inserted.ok()) return inserted.status();
    id = PgInt64(inserted->get(), 0, 0);
    // Before any frame of the session is enqueued: the writer's COPY needs its partition.
    return internal::PgEnsurePartition(conn, path(), id);
  });
  if (!status.ok()) return status;
  return id;
}

Status PgDatabase::FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                                 const std::string& stats) {
  const char* text = internal::StatusText(status);
  if (status == SessionStatus::kLive || !text) {
    return InvalidArgument(path() + ": session " + std::to_string(id) +
                           ": cannot finish as status " + std::to_string(static_cast<int>(status)));
  }
  if (!writer_) return ReadOnly("FinishSession");
  return writer_->Call([&](PGconn* conn) -> Status {
    auto updated = PgExec(
        conn, path(), "UPDATE sessions SET status = $2, ended_us = $3, stats = $4 WHERE id = $1",
        PgParams().Int64(id).Text(text).Int64(ended_us).Bytes(stats));
    if (!updated.ok()) return updated.status();
    if (std::string_view(PQcmdTuples(updated->get())) == "0")
      return NotFound(path() + ": session " + std::to_string(id) + ": not found");
    return Status::Ok();
  });
}

Status PgDatabase::UpsertAssembly(const std::string& name, const std::string& spec,
                                  const std::string& content_hash) {
  if (!writer_) return ReadOnly("UpsertAssembly");
  return writer_->Call([&](PGconn* conn) -> Status {
    return PgExec(conn, path(),
                  "INSERT INTO assemblies (name, spec, content_hash, updated_us) "
                  "VALUES ($1, $2, $3, $4) ON CONFLICT (name) DO UPDATE SET spec = excluded.spec, "
                  "content_hash = excluded.content_hash, updated_us = excluded.updated_us",
                  PgParams().Text(name).Bytes(spec).Text(content_hash).Int64(WallNowUs()))
        .status();
  });
}

// Read-only: nothing can be queued, so there is nothing to flush and nothing was written.
Status PgDatabase::Flush() { return writer_ ? writer_->Flush() : Status::Ok(); }
bool PgDatabase::EnqueueFrame(FrameRecord frame) {
  return writer_ && writer_->Enqueue(std::move(frame));
}
bool PgDatabase::EnqueueInput(InputRecord input) {
  return writer_ && writer_->Enqueue(std::move(input));
}
bool PgDatabase::EnqueueEvent(EventRecord event) {
  return writer_ && writer_->Enqueue(std::move(event));
}
WriterStats PgDatabase::writer_stats() const { return writer_ ? writer_->stats() : WriterStats{}; }

Result<SessionRecord> PgDatabase::GetSession(int64_t id) {
  std::optional<SessionRecord> found;
  bool parsed = false;
  DEMOCAP_RETURN_IF_ERROR(Stream(
      "get session", std::string("SELECT ") + kSessionColumns + " FROM sessions WHERE id = $1",
      PgParams().Int64(id), [&](const PGresult* r, int row) {
        parsed = ReadSessionRow(r, row, &found.emplace());
        return false;
      }));
  if (!found) return NotFound(path() + ": session " + std::to_string(id) + ": not found");
  if (!parsed) return Internal(path() + ": session " + std::to_string(id) + ": unknown status");
  return *std::move(found);
}

Result<std::vector<SessionRecord>> PgDatabase::ListSessions(const SessionFilter& filter) {
  if (filter.limit < 1) {
    return InvalidArgument("SessionFilter.limit: " + std::to_string(filter.limit) + " < 1");
  }
  const char* status = filter.status ? internal::StatusText(*filter.status) : nullptr;
  if (filter.status && !status) {
    return InvalidArgument("SessionFilter.status: unknown value " +
                           std::to_string(static_cast<int>(*filter.status)));
  }
  // The conditions of the SQLite query (sqlite_readers.h), the absent ones folded away here so
  // that the planner sees only what filters.
  std::string sql = std::string("SELECT ") + kSessionColumns + " FROM sessions WHERE id < $1";
  PgParams params;
  params.Int64(filter.before_id > 0 ? filter.before_id : std::numeric_limits<int64_t>::max());
  const auto next = [&](const char* condition) {
    sql += std::string(" AND ") + condition + std::to_string(params.size() + 1);
  };
  const auto text = [&](const char* condition, const std::string& v) {
    if (v.empty()) return;
    next(condition);
    params.Text(v);
  };
  const auto number = [&](const char* condition, int64_t v) {
    if (v == 0) return;
    next(condition);
    params.Int64(v);
  };
  if (status) text("status = $", status);
  text("assembly = $", filter.assembly);
  text("operator = $", filter.operator_name);
  number("created_us > $", filter.created_after_us);
  number("created_us < $", filter.created_before_us);
  text("assembly_hash = $", filter.assembly_hash);
  if (filter.complete) sql += " AND mates_total > 0 AND mates_assembled = mates_total";
  // mates_assembled and frame_count are never negative: 0 bounds filter nothing.
  number("mates_assembled >= $", filter.min_mates_assembled);
  number("frame_count >= $", filter.min_frames);
  number("frame_count <= $", filter.max_frames);
  text("station = $", filter.station);
  if (!filter.include_deleted) sql += " AND deleted_us = 0";
  sql += " ORDER BY id DESC LIMIT " + std::to_string(filter.limit);
  std::vector<SessionRecord> sessions;
  bool parsed = true;
  DEMOCAP_RETURN_IF_ERROR(
      Stream("list sessions", sql, std::move(params), [&](const PGresult* r, int row) {
        parsed &= ReadSessionRow(r, row, &sessions.emplace_back());
        return true;
      }));
  if (!parsed) return Internal(path() + ": list sessions: a session has an unknown status");
  return sessions;
}

Result<AssemblyRecord> PgDatabase::GetAssembly(const std::string& name) {
  std::optional<AssemblyRecord> found;
  DEMOCAP_RETURN_IF_ERROR(Stream(
      "get assembly", "SELECT name, spec, content_hash, updated_us FROM assemblies WHERE name = $1",
      PgParams().Text(name), [&](const PGresult* r, int row) {
        found = AssemblyRecord{std::string(PgBytes(r, row, 0)), std::string(PgBytes(r, row, 1)),
                               std::string(PgBytes(r, row, 2)), PgInt64(r, row, 3)};
        return false;
      }));
  if (!found) return NotFound(path() + ": assembly " + name + ": not found");
  return *std::move(found);
}

Status PgDatabase::ReadFrames(int64_t session, int64_t from_tick, int64_t to_tick,
                              const std::function<bool(const FrameRecord&)>& fn) {
  FrameRecord frame{.session_id = session};
  return StreamForSession(
      session, "read frames",
      "SELECT tick, time_us, data FROM frames WHERE session = $1 AND tick BETWEEN $2 AND $3 "
      "ORDER BY tick",
      PgParams().Int64(session).Int64(from_tick).Int64(UpperBound(to_tick)),
      [&](const PGresult* r, int row) {
        frame.tick = PgInt64(r, row, 0);
        frame.time_us = PgInt64(r, row, 1);
        PgBytes(r, row, 2, &frame.data);
        return fn(frame);
      });
}

Status PgDatabase::ReadFramesByTime(int64_t session, int64_t from_time_us, int64_t to_time_us,
                                    const std::function<bool(const FrameRecord&)>& fn) {
  FrameRecord frame{.session_id = session};
  return StreamForSession(
      session, "read frames by time",
      "SELECT tick, time_us, data FROM frames WHERE session = $1 AND time_us BETWEEN $2 AND $3 "
      "ORDER BY time_us, tick",
      PgParams().Int64(session).Int64(from_time_us).Int64(UpperBound(to_time_us)),
      [&](const PGresult* r, int row) {
        frame.tick = PgInt64(r, row, 0);
        frame.time_us = PgInt64(r, row, 1);
        PgBytes(r, row, 2, &frame.data);
        return fn(frame);
      });
}

Status PgDatabase::ReadEvents(int64_t session, const std::vector<int32_t>& kinds,
                              const std::function<bool(const EventRecord&)>& fn) {
  EventRecord event{.session_id = session};
  return StreamForSession(
      session, "read events",
      "SELECT tick, kind, data, time_us, mate FROM events WHERE session = $1 ORDER BY tick, id",
      PgParams().Int64(session), [&](const PGresult* r, int row) {
        event.kind = PgInt32(r, row, 1);
        if (!kinds.empty() && std::find(kinds.begin(), kinds.end(), event.kind) == kinds.end())
          return true;
        event.tick = PgInt64(r, row, 0);
        PgBytes(r, row, 2, &event.data);
        event.time_us = PgInt64(r, row, 3);
        PgBytes(r, row, 4, &event.mate);
        return fn(event);
      });
}

Status PgDatabase::QueryEvents(const EventQuery& query,
                               const std::function<bool(const QueriedEvent&)>& fn) {
  if (query.limit < 1) {
    return InvalidArgument("EventQuery.limit: " + std::to_string(query.limit) + " < 1");
  }
  // Kinds are integers, written into the statement as an array literal.
  std::string kinds;
  for (size_t i = 0; i < query.kinds.size(); ++i)
    kinds += (i ? "," : "") + std::to_string(query.kinds[i]);
  std::string sql =
      "SELECT e.id, e.session, e.tick, e.kind, e.data, e.time_us, e.mate FROM events e "
      "WHERE e.id > $1 AND e.time_us > $2 AND e.time_us < $3 "
      "AND ($4 = '' OR e.session IN (SELECT id FROM sessions WHERE assembly = $4))";
  if (!kinds.empty()) sql += " AND e.kind = ANY('{" + kinds + "}'::integer[])";
  sql += " ORDER BY e.id LIMIT " + std::to_string(query.limit);
  QueriedEvent found;
  return Stream(
      "query events", sql,
      PgParams()
          .Int64(query.after_id)
          .Int64(query.after_us > 0 ? query.after_us : std::numeric_limits<int64_t>::min())
          .Int64(query.before_us > 0 ? query.before_us : std::numeric_limits<int64_t>::max())
          .Text(query.assembly),
      [&](const PGresult* r, int row) {
        found.id = PgInt64(r, row, 0);
        found.event.session_id = PgInt64(r, row, 1);
        found.event.tick = PgInt64(r, row, 2);
        found.event.kind = PgInt32(r, row, 3);
        PgBytes(r, row, 4, &found.event.data);
        found.event.time_us = PgInt64(r, row, 5);
        PgBytes(r, row, 6, &found.event.mate);
        return fn(found);
      });
}

Status PgDatabase::ReadInputs(int64_t session, int64_t from_tick, int64_t to_tick,
                              const std::function<bool(const InputRecord&)>& fn) {
  InputRecord input{.session_id = session};
  return StreamForSession(session, "read inputs",
                          "SELECT tick, sequence, side, applied, received_us, data FROM inputs "
                          "WHERE session = $1 AND tick BETWEEN $2 AND $3 ORDER BY tick, id",
                          PgParams().Int64(session).Int64(from_tick).Int64(UpperBound(to_tick)),
                          [&](const PGresult* r, int row) {
                            input.tick = PgInt64(r, row, 0);
                            input.sequence = static_cast<uint64_t>(PgInt64(r, row, 1));
                            input.side = PgInt32(r, row, 2);
                            input.applied = internal::PgBool(r, row, 3);
                            input.received_us = PgInt64(r, row, 4);
                            PgBytes(r, row, 5, &input.data);
                            return fn(input);
                          });
}

}  // namespace democap::storage
