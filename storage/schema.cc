#include "storage/schema.h"

#include <array>
#include <string>

#include "storage/sqlite.h"

namespace democap::storage::internal {
namespace {

// frames is a rowid table with a separate UNIQUE (session, tick) index: a WITHOUT ROWID table
// keeps whole rows in its key b-tree, which SQLite advises only for rows under ~1/20 of a
// page; with 2 KB blobs it measured ~19k inserts/s against ~77k/s for the rowid table.
// frame_count and last_tick are maintained by the writer in the same transaction as the
// frames they count (docs/storage.md, "Counts").
constexpr std::string_view kV1 = R"sql(
CREATE TABLE assemblies (
  name TEXT PRIMARY KEY,
  spec BLOB NOT NULL,
  content_hash TEXT NOT NULL,
  updated_us INTEGER NOT NULL
);
CREATE TABLE sessions (
  id INTEGER PRIMARY KEY,
  assembly TEXT NOT NULL,
  name TEXT NOT NULL,
  operator TEXT NOT NULL,
  status TEXT NOT NULL CHECK (status IN ('live', 'ended', 'interrupted', 'failed')),
  created_us INTEGER NOT NULL,
  ended_us INTEGER NOT NULL DEFAULT 0,
  frame_count INTEGER NOT NULL DEFAULT 0,
  last_tick INTEGER NOT NULL DEFAULT -1,
  settings BLOB NOT NULL,
  stats BLOB NOT NULL DEFAULT x'',
  resimulated_from TEXT NOT NULL DEFAULT ''
);
CREATE INDEX sessions_status ON sessions (status);
CREATE TABLE frames (
  id INTEGER PRIMARY KEY,
  session INTEGER NOT NULL REFERENCES sessions (id),
  tick INTEGER NOT NULL,
  time_us INTEGER NOT NULL,
  data BLOB NOT NULL,
  UNIQUE (session, tick)
);
CREATE INDEX frames_time ON frames (session, time_us);
CREATE TABLE inputs (
  id INTEGER PRIMARY KEY,
  session INTEGER NOT NULL REFERENCES sessions (id),
  tick INTEGER NOT NULL,
  sequence INTEGER NOT NULL,
  side INTEGER NOT NULL,
  applied INTEGER NOT NULL CHECK (applied IN (0, 1)),
  received_us INTEGER NOT NULL,
  data BLOB NOT NULL
);
CREATE INDEX inputs_session_tick ON inputs (session, tick);
CREATE TABLE events (
  id INTEGER PRIMARY KEY,
  session INTEGER NOT NULL REFERENCES sessions (id),
  tick INTEGER NOT NULL,
  kind INTEGER NOT NULL,
  data BLOB NOT NULL
);
CREATE INDEX events_session_tick ON events (session, tick);
CREATE INDEX events_kind ON events (kind);
)sql";

// A robot run (issue 13): the captured session whose program it executes
// and the workcell it ran in; '' for other sessions.
constexpr std::string_view kV2 = R"sql(
ALTER TABLE sessions ADD COLUMN robot_run_of TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN workcell TEXT NOT NULL DEFAULT '';
)sql";

// Which assembly exactly (issue 16): the content hash of the session's
// assembly folder (spec and meshes) and the server's version at creation.
// Queries over the archive (issue 16): the assembly's mate count at creation
// and the distinct mates ASSEMBLED so far, which the writer maintains in the
// transaction of the events it counts; each event's wall time and mate.
constexpr std::string_view kV3 = R"sql(
ALTER TABLE sessions ADD COLUMN assembly_hash TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN server_version TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN mates_total INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN mates_assembled INTEGER NOT NULL DEFAULT 0;
ALTER TABLE events ADD COLUMN time_us INTEGER NOT NULL DEFAULT 0;
ALTER TABLE events ADD COLUMN mate TEXT NOT NULL DEFAULT '';
CREATE INDEX sessions_assembly ON sessions (assembly, assembly_hash);
CREATE INDEX events_session_kind ON events (session, kind, mate);
CREATE INDEX events_kind_time ON events (kind, time_us);
)sql";

// Audit (issue 15): who (token name, peer) did what to which session.
// A deleted session keeps its row (ids are never reused, the audit names
// it) with deleted_us set; its frames, inputs and events are gone.
constexpr std::string_view kV4 = R"sql(
CREATE TABLE audit (
  id INTEGER PRIMARY KEY,
  time_us INTEGER NOT NULL,
  principal TEXT NOT NULL,
  peer TEXT NOT NULL,
  action TEXT NOT NULL,
  session INTEGER NOT NULL DEFAULT 0,
  detail TEXT NOT NULL DEFAULT ''
);
CREATE INDEX audit_time ON audit (time_us);
CREATE INDEX audit_session ON audit (session);
ALTER TABLE sessions ADD COLUMN deleted_us INTEGER NOT NULL DEFAULT 0;
)sql";

// Sync to an archive (issue 18 item 3, storage/sync.h): when the station's session was pushed
// to the PostgreSQL archive and verified there; 0 until then.
constexpr std::string_view kV5 = R"sql(
ALTER TABLE sessions ADD COLUMN archived_us INTEGER NOT NULL DEFAULT 0;
)sql";

constexpr std::array<std::string_view, 5> kMigrations = {kV1, kV2, kV3, kV4, kV5};

// The first column of the first row; 0 without a row.
Result<int> QueryInt(sqlite3* db, const char* sql) {
  auto stmt = Prepare(db, sql);
  if (!stmt.ok()) return stmt.status();
  const int rc = sqlite3_step(stmt->get());
  if (rc == SQLITE_DONE) return 0;
  if (rc != SQLITE_ROW) return Error(db, sql);
  return sqlite3_column_int(stmt->get(), 0);
}

Status Fail(sqlite3* db, const std::string& what) {
  Status error = Error(db, what);
  if (!sqlite3_get_autocommit(db)) sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
  return error;
}

}  // namespace

std::span<const std::string_view> Migrations() { return kMigrations; }

int SchemaVersion() { return static_cast<int>(kMigrations.size()); }

Result<int> ReadSchemaVersion(sqlite3* db) {
  // Checked first: a statement naming schema_version does not prepare before the table exists.
  auto exists = QueryInt(db, "SELECT 1 FROM sqlite_schema WHERE name = 'schema_version'");
  if (!exists.ok() || *exists == 0) return exists;
  return QueryInt(db, "SELECT version FROM schema_version WHERE id = 1");
}

Status Migrate(sqlite3* db, std::span<const std::string_view> steps) {
  const int target = static_cast<int>(steps.size());
  DEMOCAP_RETURN_IF_ERROR(Exec(db,
                               "CREATE TABLE IF NOT EXISTS schema_version ("
                               "id INTEGER PRIMARY KEY CHECK (id = 1), version INTEGER NOT NULL)"));
  for (;;) {
    // IMMEDIATE: the version is read under the write lock, so two processes opening the same
    // new file cannot both run a step.
    if (sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
      return Fail(db, "begin migration");
    }
    auto version = ReadSchemaVersion(db);
    if (!version.ok()) return Fail(db, "read schema_version");
    if (*version > target) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      return FailedPrecondition(std::string(sqlite3_db_filename(db, "main")) + ": schema version " +
                                std::to_string(*version) + " is newer than this build's " +
                                std::to_string(target));
    }
    if (*version == target) return Exec(db, "COMMIT");
    const std::string step = "migration to schema version " + std::to_string(*version + 1);
    const std::string sql(steps[*version]);
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) {
      return Fail(db, step);
    }
    const std::string bump = "INSERT INTO schema_version (id, version) VALUES (1, " +
                             std::to_string(*version + 1) +
                             ") ON CONFLICT (id) DO UPDATE SET version = excluded.version";
    if (sqlite3_exec(db, bump.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK ||
        sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
      return Fail(db, step);
    }
  }
}

const char* StatusText(SessionStatus status) {
  switch (status) {
    case SessionStatus::kLive:
      return "live";
    case SessionStatus::kEnded:
      return "ended";
    case SessionStatus::kInterrupted:
      return "interrupted";
    case SessionStatus::kFailed:
      return "failed";
  }
  return nullptr;
}

bool ParseStatusText(std::string_view text, SessionStatus* status) {
  for (SessionStatus s : {SessionStatus::kLive, SessionStatus::kEnded, SessionStatus::kInterrupted,
                          SessionStatus::kFailed}) {
    if (text == StatusText(s)) {
      *status = s;
      return true;
    }
  }
  return false;
}

}  // namespace democap::storage::internal
