#include "storage/sync.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstring>
#include <utility>

#include "server/common/clock.h"
#include "server/common/input_text.h"
#include "storage/pg.h"
#include "storage/pg_schema.h"
#include "storage/schema.h"
#include "storage/sqlite.h"
#include "storage/sqlite_readers.h"

namespace democap::storage {

using internal::PgBytes;
using internal::PgCopyBuffer;
using internal::PgExec;
using internal::PgInt64;
using internal::PgParams;

namespace {

constexpr int kConnectTimeoutS = 5;

constexpr const char* kPending =
    "SELECT id FROM sessions WHERE status IN ('ended', 'interrupted') AND archived_us = 0 "
    "AND deleted_us = 0 ORDER BY id";
constexpr const char* kStationFrames =
    "SELECT tick, time_us, data FROM frames WHERE session = ?1 ORDER BY tick";
constexpr const char* kStationInputs =
    "SELECT tick, sequence, side, applied, received_us, data FROM inputs WHERE session = ?1 "
    "ORDER BY tick, id";
constexpr const char* kStationEvents =
    "SELECT tick, kind, data, time_us, mate FROM events WHERE session = ?1 ORDER BY tick, id";
constexpr const char* kCopyFrames =
    "COPY frames (session, tick, time_us, data) FROM STDIN (FORMAT binary)";
constexpr const char* kCopyInputs =
    "COPY inputs (session, tick, sequence, side, applied, received_us, data) "
    "FROM STDIN (FORMAT binary)";
constexpr const char* kCopyEvents =
    "COPY events (session, tick, kind, data, time_us, mate) FROM STDIN (FORMAT binary)";

// Steps `stmt` (already bound), calling row() per row; "<file>: <what>: <SQLite's message>".
template <typename RowFn>
Status EachRow(sqlite3* db, sqlite3_stmt* stmt, std::string_view what, RowFn&& row) {
  for (;;) {
    const int rc = sqlite3_step(stmt);
    if (rc == SQLITE_DONE) return Status::Ok();
    if (rc != SQLITE_ROW) return internal::Error(db, what);
    DEMOCAP_RETURN_IF_ERROR(row(stmt));
  }
}

// One SQLite statement over the rows of one session.
Result<internal::Statement> ForSession(sqlite3* db, const char* sql, int64_t session) {
  auto stmt = internal::Prepare(db, sql);
  if (!stmt.ok()) return stmt.status();
  if (sqlite3_bind_int64(stmt->get(), 1, session) != SQLITE_OK)
    return internal::Error(db, "bind session");
  return stmt;
}

class Pusher {
 public:
  Pusher(sqlite3* lite, PGconn* pg, std::string where, const SyncOptions& options)
      : lite_(lite), pg_(pg), where_(std::move(where)), o_(options) {}

  // Pushes (or finds) station session `id` and marks it archived in the station's file.
  Result<SyncedSession> Sync(int64_t id) {
    const auto start = std::chrono::steady_clock::now();
    SyncedSession out{.station_id = id};
    // One read transaction: the session and its rows from one snapshot.
    DEMOCAP_RETURN_IF_ERROR(internal::Exec(lite_, "BEGIN"));
    Status pushed = Push(id, &out);
    (void)internal::Exec(lite_, "COMMIT");  // read-only: nothing to lose
    if (!pushed.ok()) return pushed;
    auto mark = internal::Prepare(lite_, "UPDATE sessions SET archived_us = ?1 WHERE id = ?2");
    if (!mark.ok()) return mark.status();
    if (sqlite3_bind_int64(mark->get(), 1, WallNowUs()) != SQLITE_OK ||
        sqlite3_bind_int64(mark->get(), 2, id) != SQLITE_OK ||
        sqlite3_step(mark->get()) != SQLITE_DONE)
      return internal::Error(lite_, "session " + std::to_string(id) + ": mark archived");
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
  }

 private:
  std::string Where(int64_t id) const {
    return where_ + ": station " + o_.station + " session " + std::to_string(id);
  }

  Status Push(int64_t id, SyncedSession* out) {
    SessionRecord s;
    {
      auto stmt = internal::Prepare(lite_, internal::Sql(internal::kGetSession));
      if (!stmt.ok()) return stmt.status();
      sqlite3_bind_int64(stmt->get(), 1, id);
      const int rc = sqlite3_step(stmt->get());
      if (rc == SQLITE_DONE) return NotFound(Where(id) + ": not in the station's file");
      if (rc != SQLITE_ROW || !internal::ReadSessionRow(stmt->get(), &s))
        return internal::Error(lite_, "session " + std::to_string(id) + ": read");
    }
    const std::string where = Where(id);
    auto found =
        PgExec(pg_, where, "SELECT id FROM sessions WHERE station = $1 AND station_session_id = $2",
               PgParams().Text(o_.station).Int64(id));
    if (!found.ok()) return found.status();
    if (PQntuples(found->get()) > 0) {
      out->archive_id = PgInt64(found->get(), 0, 0);
      out->found = true;
      return VerifyFound(s, out);
    }
    // The archive's id first, outside the transaction, so that its frames partition exists
    // before the COPY (an id of a push that rolls back is never used: a gap).
    auto next = PgExec(pg_, where, "SELECT nextval(pg_get_serial_sequence('sessions', 'id'))");
    if (!next.ok()) return next.status();
    out->archive_id = PgInt64(next->get(), 0, 0);
    DEMOCAP_RETURN_IF_ERROR(internal::PgEnsurePartition(pg_, where, out->archive_id));
    DEMOCAP_RETURN_IF_ERROR(internal::PgExecScript(pg_, where, "BEGIN"));
    // Other sessions it names are the station's ids: the archive's, if synced, else ''.
    auto resimulated_from = ArchiveIdOf(s.resimulated_from);
    auto robot_run_of = ArchiveIdOf(s.robot_run_of);
    if (!resimulated_from.ok()) return resimulated_from.status();
    if (!robot_run_of.ok()) return robot_run_of.status();
    auto inserted = PgExec(
        pg_, where,
        "INSERT INTO sessions (id, assembly, name, operator, status, created_us, ended_us, "
        "frame_count, last_tick, settings, stats, resimulated_from, robot_run_of, workcell, "
        "assembly_hash, server_version, mates_total, mates_assembled, station, "
        "station_session_id) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, "
        "$14, $15, $16, $17, $18, $19, $20)",
        PgParams()
            .Int64(out->archive_id)
            .Text(s.assembly)
            .Text(s.name)
            .Text(s.operator_name)
            .Text(internal::StatusText(s.status))
            .Int64(s.created_us)
            .Int64(s.ended_us)
            .Int64(s.frame_count)
            .Int64(s.last_tick)
            .Bytes(s.settings)
            .Bytes(s.stats)
            .Text(*resimulated_from)
            .Text(*robot_run_of)
            .Text(s.workcell)
            .Text(s.assembly_hash)
            .Text(s.server_version)
            .Int64(s.mates_total)
            .Int64(s.mates_assembled)
            .Text(o_.station)
            .Int64(id));
    if (!inserted.ok()) return inserted.status();
    FrameDigest station;
    DEMOCAP_RETURN_IF_ERROR(CopyFrames(s, out->archive_id, &station));
    DEMOCAP_RETURN_IF_ERROR(CopyInputs(id, out->archive_id, &out->inputs));
    DEMOCAP_RETURN_IF_ERROR(CopyEvents(id, out->archive_id, &out->events));
    DEMOCAP_RETURN_IF_ERROR(Verify(s, station, out));
    return internal::PgExecScript(pg_, where, "COMMIT");
  }

  Result<std::string> ArchiveIdOf(const std::string& station_id) {
    if (station_id.empty()) return station_id;
    auto id = ParseSessionId(station_id, "session");
    if (!id.ok()) return std::string();
    auto found = PgExec(pg_, where_,
                        "SELECT id FROM sessions WHERE station = $1 AND station_session_id = $2",
                        PgParams().Text(o_.station).Int64(*id));
    if (!found.ok()) return found.status();
    if (PQntuples(found->get()) == 0) return std::string();
    return std::to_string(PgInt64(found->get(), 0, 0));
  }

  // Sends `b` when it holds part_bytes (or `last`).
  Status Send(PgCopyBuffer& b, bool last, std::string_view where) {
    if (last) b.Finish();
    if (!last && static_cast<int64_t>(b.data().size()) < o_.part_bytes) return Status::Ok();
    DEMOCAP_RETURN_IF_ERROR(internal::PgCopyPut(pg_, where, b.data()));
    b.Clear();
    return Status::Ok();
  }

  Status CopyFrames(const SessionRecord& s, int64_t archive_id, FrameDigest* digest) {
    const std::string where = Where(s.id);
    auto stmt = ForSession(lite_, kStationFrames, s.id);
    if (!stmt.ok()) return stmt.status();
    DEMOCAP_RETURN_IF_ERROR(internal::PgCopyStart(pg_, where, kCopyFrames));
    PgCopyBuffer b;
    // Not inside DEMOCAP_RETURN_IF_ERROR: the row function uses it.
    Status read = EachRow(lite_, stmt->get(), "read frames", [&](sqlite3_stmt* row) {
      const int64_t tick = sqlite3_column_int64(row, 0), time_us = sqlite3_column_int64(row, 1);
      const auto* data = static_cast<const char*>(sqlite3_column_blob(row, 2));
      const std::string_view bytes(data ? data : "", data ? sqlite3_column_bytes(row, 2) : 0);
      digest->Add(tick, time_us, bytes);
      b.Row(4);
      b.Int64(archive_id);
      b.Int64(tick);
      b.Int64(time_us);
      b.Bytes(bytes);
      const size_t before = b.data().size();
      DEMOCAP_RETURN_IF_ERROR(Send(b, false, where));
      if (b.data().size() < before && o_.on_frames && !o_.on_frames(s.id, digest->frames()))
        return Unavailable(where + ": push abandoned after " + std::to_string(digest->frames()) +
                           " frames (rolled back)");
      return Status::Ok();
    });
    DEMOCAP_RETURN_IF_ERROR(read);
    DEMOCAP_RETURN_IF_ERROR(Send(b, true, where));
    return internal::PgCopyEnd(pg_, where, kCopyFrames);
  }

  Status CopyInputs(int64_t id, int64_t archive_id, int64_t* n) {
    const std::string where = Where(id);
    auto stmt = ForSession(lite_, kStationInputs, id);
    if (!stmt.ok()) return stmt.status();
    DEMOCAP_RETURN_IF_ERROR(internal::PgCopyStart(pg_, where, kCopyInputs));
    PgCopyBuffer b;
    DEMOCAP_RETURN_IF_ERROR(EachRow(lite_, stmt->get(), "read inputs", [&](sqlite3_stmt* row) {
      ++*n;
      b.Row(7);
      b.Int64(archive_id);
      b.Int64(sqlite3_column_int64(row, 0));
      b.Int64(sqlite3_column_int64(row, 1));  // a uint64 as the int64 of the same bits
      b.Int32(sqlite3_column_int(row, 2));
      b.Bool(sqlite3_column_int(row, 3) != 0);
      b.Int64(sqlite3_column_int64(row, 4));
      b.Bytes(internal::ColumnBytes(row, 5));
      return Send(b, false, where);
    }));
    DEMOCAP_RETURN_IF_ERROR(Send(b, true, where));
    return internal::PgCopyEnd(pg_, where, kCopyInputs);
  }

  Status CopyEvents(int64_t id, int64_t archive_id, int64_t* n) {
    const std::string where = Where(id);
    auto stmt = ForSession(lite_, kStationEvents, id);
    if (!stmt.ok()) return stmt.status();
    DEMOCAP_RETURN_IF_ERROR(internal::PgCopyStart(pg_, where, kCopyEvents));
    PgCopyBuffer b;
    DEMOCAP_RETURN_IF_ERROR(EachRow(lite_, stmt->get(), "read events", [&](sqlite3_stmt* row) {
      ++*n;
      b.Row(6);
      b.Int64(archive_id);
      b.Int64(sqlite3_column_int64(row, 0));
      b.Int32(sqlite3_column_int(row, 1));
      b.Bytes(internal::ColumnBytes(row, 2));
      b.Int64(sqlite3_column_int64(row, 3));
      b.Bytes(internal::ColumnBytes(row, 4));
      return Send(b, false, where);
    }));
    DEMOCAP_RETURN_IF_ERROR(Send(b, true, where));
    return internal::PgCopyEnd(pg_, where, kCopyEvents);
  }

  // The archive's frames of `archive_id` in tick order, and its inputs' and events' counts.
  Status ReadArchive(int64_t station_id, int64_t archive_id, FrameDigest* digest, int64_t* inputs,
                     int64_t* events) {
    const std::string where = Where(station_id);
    bool cancelled = false;
    DEMOCAP_RETURN_IF_ERROR(internal::PgStream(
        pg_, where, "SELECT tick, time_us, data FROM frames WHERE session = $1 ORDER BY tick",
        PgParams().Int64(archive_id),
        [&](const PGresult* r, int row) {
          digest->Add(PgInt64(r, row, 0), PgInt64(r, row, 1), PgBytes(r, row, 2));
          return true;
        },
        &cancelled));
    auto counts = PgExec(pg_, where,
                         "SELECT (SELECT count(*) FROM inputs WHERE session = $1), "
                         "(SELECT count(*) FROM events WHERE session = $1)",
                         PgParams().Int64(archive_id));
    if (!counts.ok()) return counts.status();
    *inputs = PgInt64(counts->get(), 0, 0);
    *events = PgInt64(counts->get(), 0, 1);
    return Status::Ok();
  }

  // Compares the station's frames (digest), frame_count and row counts in `out` with the
  // archive's rows of out->archive_id.
  Status Verify(const SessionRecord& s, const FrameDigest& station, SyncedSession* out) {
    FrameDigest archive;
    int64_t inputs = 0, events = 0;
    DEMOCAP_RETURN_IF_ERROR(ReadArchive(s.id, out->archive_id, &archive, &inputs, &events));
    const std::string where = Where(s.id) + " (archive session " + std::to_string(out->archive_id) +
                              "): verification failed: ";
    if (station.frames() != s.frame_count)
      return FailedPrecondition(where + "the station's file has " +
                                std::to_string(station.frames()) + " frames, its frame_count " +
                                std::to_string(s.frame_count));
    if (archive.frames() != station.frames() || archive.value() != station.value())
      return FailedPrecondition(where + "the archive has " + std::to_string(archive.frames()) +
                                " frames, digest " + std::to_string(archive.value()) +
                                ", the station " + std::to_string(station.frames()) + ", digest " +
                                std::to_string(station.value()));
    if (inputs != out->inputs || events != out->events)
      return FailedPrecondition(where + "the archive has " + std::to_string(inputs) +
                                " inputs and " + std::to_string(events) + " events, the station " +
                                std::to_string(out->inputs) + " and " +
                                std::to_string(out->events));
    out->frames = station.frames();
    out->bytes = station.bytes();
    out->digest = station.value();
    return Status::Ok();
  }

  // A session already in the archive: the station's rows, counted and digested, against it.
  Status VerifyFound(const SessionRecord& s, SyncedSession* out) {
    FrameDigest station;
    auto frames = ForSession(lite_, kStationFrames, s.id);
    if (!frames.ok()) return frames.status();
    DEMOCAP_RETURN_IF_ERROR(EachRow(lite_, frames->get(), "read frames", [&](sqlite3_stmt* row) {
      const auto* data = static_cast<const char*>(sqlite3_column_blob(row, 2));
      station.Add(sqlite3_column_int64(row, 0), sqlite3_column_int64(row, 1),
                  std::string_view(data ? data : "", data ? sqlite3_column_bytes(row, 2) : 0));
      return Status::Ok();
    }));
    for (const auto& [sql, counter] :
         {std::pair{kStationInputs, &out->inputs}, std::pair{kStationEvents, &out->events}}) {
      int64_t* n = counter;  // a binding: not capturable by clang 14's lambdas
      auto stmt = ForSession(lite_, sql, s.id);
      if (!stmt.ok()) return stmt.status();
      DEMOCAP_RETURN_IF_ERROR(EachRow(lite_, stmt->get(), "count", [&](sqlite3_stmt*) {
        ++*n;
        return Status::Ok();
      }));
    }
    return Verify(s, station, out);
  }

  sqlite3* const lite_;
  PGconn* const pg_;
  const std::string where_;
  const SyncOptions& o_;
};

}  // namespace

void FrameDigest::Mix(const void* p, size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) {
    hash_ ^= b[i];
    hash_ *= 1099511628211ull;
  }
}

void FrameDigest::Add(int64_t tick, int64_t time_us, std::string_view data) {
  unsigned char head[24];
  const uint64_t fields[3] = {static_cast<uint64_t>(tick), static_cast<uint64_t>(time_us),
                              static_cast<uint64_t>(data.size())};
  for (int f = 0; f < 3; ++f)
    for (int i = 0; i < 8; ++i) head[f * 8 + i] = static_cast<unsigned char>(fields[f] >> (8 * i));
  Mix(head, sizeof(head));
  Mix(data.data(), data.size());
  ++frames_;
  bytes_ += static_cast<int64_t>(data.size());
}

std::string DefaultStationName() {
  char host[HOST_NAME_MAX + 1] = {};
  if (gethostname(host, sizeof(host) - 1) != 0 || !host[0]) return "station";
  return host;
}

Result<SyncReport> SyncToArchive(const std::string& station_db, const std::string& archive_url,
                                 const SyncOptions& options) {
  if (options.station.empty()) return InvalidArgument("station: empty (a station needs a name)");
  DEMOCAP_RETURN_IF_ERROR(CheckText(options.station, "station"));
  if (options.part_bytes < 1)
    return InvalidArgument("part_bytes: " + std::to_string(options.part_bytes) + " < 1");
  // Never quoted: a URL may hold a password.
  if (!IsPostgresUrl(archive_url)) return InvalidArgument("archive: not a postgresql:// URL");
  auto redacted = internal::RedactedUrl(archive_url);
  if (!redacted.ok()) {
    std::string cause = redacted.status().message();
    if (cause.starts_with("--db: ")) cause.erase(0, 6);
    return InvalidArgument("archive: " + cause);
  }
  auto lite = internal::OpenConnection(station_db, /*create=*/false);
  if (!lite.ok()) return lite.status();
  // The station's server migrated the file at its start; a file of an older build is migrated
  // here (each step in one IMMEDIATE transaction; a newer one is refused).
  DEMOCAP_RETURN_IF_ERROR(internal::Migrate(lite->get(), internal::Migrations()));
  std::vector<int64_t> pending;
  {
    auto stmt = internal::Prepare(lite->get(), kPending);
    if (!stmt.ok()) return stmt.status();
    DEMOCAP_RETURN_IF_ERROR(
        EachRow(lite->get(), stmt->get(), "pending sessions", [&](sqlite3_stmt* row) {
          pending.push_back(sqlite3_column_int64(row, 0));
          return Status::Ok();
        }));
  }
  auto pg = internal::PgConnect(archive_url, *redacted, kConnectTimeoutS);
  if (!pg.ok()) return pg.status();
  DEMOCAP_RETURN_IF_ERROR(internal::PgMigrate(pg->get(), *redacted));
  // A kill -9 of the machine may lose the last commits only after they were marked: wait
  // for the archive's WAL flush (the default, said here against a server configured off).
  DEMOCAP_RETURN_IF_ERROR(
      internal::PgExecScript(pg->get(), *redacted, "SET synchronous_commit = on"));
  SyncReport report;
  Pusher pusher(lite->get(), pg->get(), *redacted, options);
  for (int64_t id : pending) {
    auto synced = pusher.Sync(id);
    if (!synced.ok()) return synced.status();
    report.frames += synced->frames;
    report.bytes += synced->bytes;
    if (options.on_session) options.on_session(*synced);
    report.sessions.push_back(*synced);
  }
  return report;
}

ArchiveSyncer::ArchiveSyncer(std::string station_db, std::string archive_url, SyncOptions options,
                             int interval_ms)
    : station_db_(std::move(station_db)),
      archive_url_(std::move(archive_url)),
      options_(std::move(options)),
      interval_ms_(std::max(1, interval_ms)) {
  options_.on_frames = [this](int64_t, int64_t) {
    std::lock_guard lock(mu_);
    return !stop_;
  };
  auto redacted = internal::RedactedUrl(archive_url_);
  spdlog::info("archive sync of {} to {} as station '{}', every {} ms", station_db_,
               redacted.ok() ? *redacted : redacted.status().message(), options_.station,
               interval_ms_);
  thread_ = std::thread([this] { Loop(); });
}

ArchiveSyncer::~ArchiveSyncer() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void ArchiveSyncer::Wake() {
  {
    std::lock_guard lock(mu_);
    woken_ = true;
  }
  cv_.notify_all();
}

ArchiveSyncer::Stats ArchiveSyncer::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

void ArchiveSyncer::Loop() {
  int backoff_ms = 0;  // 0: the last round succeeded
  for (;;) {
    auto report = SyncToArchive(station_db_, archive_url_, options_);
    {
      std::lock_guard lock(mu_);
      if (stop_) return;
      ++stats_.rounds;
      if (report.ok()) {
        stats_.sessions += static_cast<int64_t>(report->sessions.size());
        stats_.frames += report->frames;
        stats_.last_error.clear();
      } else {
        ++stats_.failed_rounds;
        stats_.last_error = report.status().message();
      }
    }
    if (report.ok()) {
      if (backoff_ms > 0) spdlog::info("archive sync: the archive is back");
      backoff_ms = 0;
      if (!report->sessions.empty())
        spdlog::info("archive sync: {} session(s), {} frames pushed", report->sessions.size(),
                     report->frames);
    } else {
      backoff_ms = std::clamp(backoff_ms * 2, 1000, 60000);
      spdlog::warn("archive sync failed (retry in {} s): {}", backoff_ms / 1000,
                   report.status().message());
    }
    std::unique_lock lock(mu_);
    cv_.wait_for(lock, std::chrono::milliseconds(backoff_ms > 0 ? backoff_ms : interval_ms_),
                 [&] { return stop_ || (woken_ && backoff_ms == 0); });
    if (stop_) return;
    woken_ = false;
  }
}

}  // namespace democap::storage
