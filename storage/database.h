// democap::storage: the store (SQLite or PostgreSQL) of assemblies, sessions and, per session,
// every tick's frame, the hand inputs each tick applied, and the events it raised (DESIGN.md
// "Storage"; schema and guarantees in docs/storage.md).
//
// Records are opaque byte blobs plus the columns queries need; this module knows nothing of
// protobuf. All writes go through one writer thread per Database ("democap-writer"), the only
// writing connection, which commits what is queued in one transaction every
// batch_interval_ms. Readers use their own connections and see committed data only (WAL), so
// they never wait for the writer nor the writer for them.
//
// Crash guarantee: after kill -9 the next Open() finds every committed transaction intact; what
// was queued but not yet committed is lost: the last batch_interval_ms of records, more only if
// the writer had fallen behind (never more than max_queued_bytes). With synchronous=NORMAL a
// power loss may also roll back the last commits, never the consistency of the file.
//
// One Database per file: a second one, in this process or another, would mark the first one's
// live sessions interrupted when it opens.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "server/common/status.h"

namespace democap::storage {

// Every member of the structs below has a default initializer, so that designated initializers
// naming only some members compile warning-free under -Wextra.

// Same numbers as democap.v1.SessionStatus.
enum class SessionStatus { kLive = 1, kEnded = 2, kInterrupted = 3, kFailed = 4 };

struct NewSession {
  std::string assembly{};
  std::string name{};
  std::string operator_name{};
  int64_t created_us = 0;  // Unix time
  std::string settings{};  // opaque blob, e.g. the serialized CreateSessionRequest
  std::string resimulated_from{};
  std::string robot_run_of{};    // a robot run: the captured session
  std::string workcell{};        // a robot run: its workcell
  std::string assembly_hash{};   // the assembly's content hash at creation
  std::string server_version{};  // the server's version at creation
  int64_t mates_total = 0;       // the assembly's mates
};

struct SessionRecord {
  int64_t id = 0;
  std::string assembly{};
  std::string name{};
  std::string operator_name{};
  SessionStatus status = SessionStatus::kLive;
  int64_t created_us = 0;   // Unix time
  int64_t ended_us = 0;     // Unix time; 0 if not ended (also for interrupted sessions)
  int64_t frame_count = 0;  // frames committed
  int64_t last_tick = -1;   // highest committed tick; -1 if none
  std::string settings{};
  std::string stats{};  // opaque blob stored by FinishSession
  std::string resimulated_from{};
  std::string robot_run_of{};  // a robot run: the captured session
  std::string workcell{};      // a robot run: its workcell
  std::string assembly_hash{};
  std::string server_version{};
  int64_t mates_total = 0;
  // Distinct mates of the session's stored kAssembledKind events, maintained by the writer in
  // the transaction that stores them.
  int64_t mates_assembled = 0;
  // PostgreSQL archive (storage/sync.h): the capture station a synced session came from and its
  // id there; '' and 0 for a session captured on this database's own server (and on SQLite).
  std::string station{};
  int64_t station_session_id = 0;
  int64_t deleted_us = 0;  // Unix time DeleteSession removed its data; 0 if not deleted
};

// EventRecord.kind of an event that assembles EventRecord.mate (democap.v1.EVENT_KIND_ASSEMBLED):
// the one kind the writer counts (SessionRecord.mates_assembled).
inline constexpr int32_t kAssembledKind = 9;

// Conditions are ANDed; empty strings and zero bounds match everything.
struct SessionFilter {
  std::optional<SessionStatus> status{};
  std::string assembly{};
  std::string operator_name{};
  int64_t created_after_us = 0;   // only created_us > created_after_us; 0: unbounded
  int64_t created_before_us = 0;  // only created_us < created_before_us; 0: unbounded
  std::string assembly_hash{};
  bool complete = false;  // only mates_total > 0 and mates_assembled = mates_total
  int64_t min_mates_assembled = 0;
  int64_t min_frames = 0;        // only frame_count >= min_frames
  int64_t max_frames = 0;        // only frame_count <= max_frames; 0: unbounded
  std::string station{};         // only sessions synced from this station (SQLite: none has one)
  int limit = 50;                // at least 1
  int64_t before_id = 0;         // paging: only ids < before_id (the last id of the previous page)
  bool include_deleted = false;  // false: only deleted_us = 0 (sessions not deleted)
};

struct FrameRecord {
  int64_t session_id = 0;
  int64_t tick = 0;     // unique per session
  int64_t time_us = 0;  // session time
  std::string data{};   // serialized frame
};

struct InputRecord {
  int64_t session_id = 0;
  int64_t tick = 0;  // the tick that applied or superseded it
  uint64_t sequence = 0;
  int32_t side = 0;
  bool applied = false;
  int64_t received_us = 0;
  std::string data{};  // serialized sample
};

struct EventRecord {
  int64_t session_id = 0;
  int64_t tick = 0;
  int32_t kind = 0;     // democap.v1.EventKind
  std::string data{};   // serialized event
  int64_t time_us = 0;  // Unix wall time of the tick that raised it
  std::string mate{};   // the mate it concerns, if any
};

// Events across sessions (Database::QueryEvents); conditions are ANDed.
struct EventQuery {
  std::vector<int32_t> kinds{};  // empty: every kind
  std::string assembly{};        // '': every assembly
  int64_t after_us = 0;          // only time_us > after_us; 0: unbounded
  int64_t before_us = 0;         // only time_us < before_us; 0: unbounded
  int limit = 100;               // at least 1
  int64_t after_id = 0;          // paging: only events after this one (QueriedEvent.id)
};

struct QueriedEvent {
  int64_t id = 0;  // increases in the order events were stored
  EventRecord event{};
};

struct AssemblyRecord {
  std::string name{};
  std::string spec{};
  std::string content_hash{};
  int64_t updated_us = 0;  // Unix time of the last UpsertAssembly
};

// Who did what to which session (issue 15 item 3; docs/security.md).
struct AuditRecord {
  int64_t id = 0;
  int64_t time_us = 0;      // Unix time; 0 in AddAudit: now
  std::string principal{};  // token name, "cert:CN", or "" (no tokens)
  std::string peer{};       // gRPC peer, e.g. "ipv4:127.0.0.1:51234"
  std::string action{};     // create, end, export-csv, export-hdf5, plan, resim, ...
  int64_t session = 0;      // 0: none
  std::string detail{};
};

// What DeleteSession removed and gave back.
struct DeleteReport {
  int64_t frames = 0, inputs = 0, events = 0;           // rows deleted
  int64_t file_bytes_before = 0, file_bytes_after = 0;  // the main file, after a checkpoint
  std::string reclaim{};                                // "incremental_vacuum" or "VACUUM"
};

struct DatabaseOptions {
  // Bound of the write queue, in record bytes (blob sizes plus a fixed per-record overhead),
  // counting records from the moment they are enqueued until their batch has committed.
  size_t max_queued_bytes = 256 << 20;
  // A batch is committed this often, or as soon as min(max_queued_bytes / 4, 4 MB) waits.
  int batch_interval_ms = 100;
  // synchronous=NORMAL (survives a process crash; a power loss may roll back the last
  // commits); false: FULL, an fsync per commit.
  bool synchronous_normal = true;
  // 0: unlimited. Otherwise writes that would grow the database past this many bytes fail as
  // on a full disk (SQLite's max_page_count), for quotas and for testing that failure.
  int64_t max_file_bytes = 0;
  // PostgreSQL only (an archive's read replica, or a role with only SELECT; docs/scale-out.md):
  // Open checks that the schema is this build's without migrating it, marks nothing
  // interrupted and starts no writer; every write (CreateSession, FinishSession,
  // UpsertAssembly, AddAudit, DeleteSession) is kFailedPrecondition naming --read-only, and
  // Enqueue*() return false. An SQLite path with it is kInvalidArgument.
  bool read_only = false;
};

// Counters since Open(); *_written count committed records only.
struct WriterStats {
  int64_t frames_written = 0;
  int64_t inputs_written = 0;
  int64_t events_written = 0;
  int64_t batches = 0;          // transactions committed by the writer
  int64_t frames_rejected = 0;  // Enqueue*() returned false: queue full
  int64_t inputs_rejected = 0;
  int64_t events_rejected = 0;
  int64_t queued_bytes = 0;     // now, by the max_queued_bytes measure
  int64_t write_errors = 0;     // failed rows (constraints) and failed transactions (I/O, full)
  int64_t records_dropped = 0;  // enqueued records that were not stored because of those
};

// Thread-safe: every method may be called from any thread, concurrently, except that no call
// may be in flight when the destructor starts. Two implementations: SQLite (a file path, the
// embedded default) and PostgreSQL (a postgresql:// URL); the behaviour stated here holds for
// both unless a comment names one (docs/storage.md, "Backends").
class Database {
 public:
  // `path` is an SQLite file path, or a postgresql:// (postgres://) URL.
  //
  // SQLite: opens or creates the file: WAL, synchronous NORMAL (or FULL), foreign keys, busy
  // timeout; runs the schema migrations still missing (each step in one transaction); marks
  // every session still live as interrupted; starts the writer thread. Errors name the path
  // and carry SQLite's message: kIoError for a missing directory or a file that is not a
  // database, kFailedPrecondition for a newer schema or a filesystem without WAL support,
  // kInvalidArgument for bad options.
  //
  // PostgreSQL: connects (connect_timeout 5 s unless the URL sets one), creates or migrates
  // the schema, marks live sessions interrupted, starts the writer. kUnavailable naming host,
  // port and libpq's cause for an unreachable server, a wrong password or a missing database;
  // kInvalidArgument for a malformed URL. path() is the URL without its password.
  static Result<std::unique_ptr<Database>> Open(const std::string& path,
                                                const DatabaseOptions& options = {});

  // Commits everything queued, stops the writer and closes the file.
  virtual ~Database();

  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Sessions that Open() found live and marked interrupted.
  int interrupted_on_open() const { return interrupted_on_open_; }

  // --- Synchronous writes. Each runs on the writer thread after it has committed everything
  // enqueued before the call, and returns once its own change is committed (or failed).
  // They wait for disk: not for tick threads.

  // Stores a live session with no frames; returns its id (ids grow, never reused).
  virtual Result<int64_t> CreateSession(const NewSession& session) = 0;

  // Sets status (not kLive), ended_us and stats. kNotFound for an unknown id,
  // kInvalidArgument for kLive or an out-of-range status.
  virtual Status FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                               const std::string& stats) = 0;

  // Inserts or replaces the assembly `name`, stamping updated_us with the current time.
  virtual Status UpsertAssembly(const std::string& name, const std::string& spec,
                                const std::string& content_hash) = 0;

  // Returns once everything enqueued before the call is committed. Returns the first error of
  // an asynchronous write (Enqueue*) since the previous Flush, if any; the records concerned
  // were dropped (counted in writer_stats()).
  virtual Status Flush() = 0;

  // --- Asynchronous writes: never wait for disk; callable from tick threads. Take the record
  // and queue it for the next batch; return false (and count it) without queuing when it would
  // take the queue past max_queued_bytes. Errors come later, logged, counted in writer_stats()
  // and returned by the next Flush(): a record the database refuses (duplicate tick, unknown
  // session) is dropped alone and the rest of its batch commits; an I/O error or a full disk
  // rolls back and drops the whole batch.
  virtual bool EnqueueFrame(FrameRecord frame) = 0;
  virtual bool EnqueueInput(InputRecord input) = 0;
  virtual bool EnqueueEvent(EventRecord event) = 0;

  // --- Readers: see everything committed when they start (one snapshot per call), run
  // concurrently with writing and each other. `fn` is called on the calling thread, in order,
  // with a record valid only during the call; it returns false to stop early (still OK). The
  // snapshot lasts as long as the call (SQLite: the WAL cannot be checkpointed past it): a
  // caller streaming to a slow client should read in tick ranges. kNotFound for an unknown
  // session.

  virtual Result<SessionRecord> GetSession(int64_t id) = 0;

  // Sessions matching `filter`, newest (highest id) first, at most filter.limit.
  virtual Result<std::vector<SessionRecord>> ListSessions(const SessionFilter& filter) = 0;

  virtual Result<AssemblyRecord> GetAssembly(const std::string& name) = 0;  // kNotFound

  // Frames with from_tick <= tick <= to_tick (to_tick -1: to the end), by tick.
  virtual Status ReadFrames(int64_t session, int64_t from_tick, int64_t to_tick,
                            const std::function<bool(const FrameRecord&)>& fn) = 0;

  // Frames with from_time_us <= time_us <= to_time_us (to_time_us -1: to the end), by time.
  virtual Status ReadFramesByTime(int64_t session, int64_t from_time_us, int64_t to_time_us,
                                  const std::function<bool(const FrameRecord&)>& fn) = 0;

  // Events of the given kinds (empty: all), by tick then order of enqueueing.
  virtual Status ReadEvents(int64_t session, const std::vector<int32_t>& kinds,
                            const std::function<bool(const EventRecord&)>& fn) = 0;

  // Events of every session matching `query`, in the order they were stored, at most
  // query.limit. Walks events_kind_time (kinds given) or the events' ids, never frames.
  virtual Status QueryEvents(const EventQuery& query,
                             const std::function<bool(const QueriedEvent&)>& fn) = 0;

  // Inputs with from_tick <= tick <= to_tick (to_tick -1: to the end), by tick then order of
  // enqueueing.
  virtual Status ReadInputs(int64_t session, int64_t from_tick, int64_t to_tick,
                            const std::function<bool(const InputRecord&)>& fn) = 0;

  // --- Audit and delete. Synchronous, on the writer thread.

  // Appends an audit row.
  virtual Status AddAudit(AuditRecord record) = 0;
  // Newest first: rows with id < before_id (0: from the newest), of `session`
  // (0: all), at most `limit` (1..10000).
  virtual Result<std::vector<AuditRecord>> ListAudit(int64_t session, int limit,
                                                     int64_t before_id = 0) = 0;
  // Removes the frames, inputs and events of a session that is not live and gives their space
  // back. SQLite: incremental_vacuum on a database created with auto_vacuum=INCREMENTAL (every
  // one Open creates), else a full VACUUM (older files); PostgreSQL: "delete" (the space is
  // reused; dropping a frames partition gives it back). The session's row stays, with
  // frame_count 0 and deleted_us set. kNotFound, kFailedPrecondition for a live or already
  // deleted session.
  virtual Result<DeleteReport> DeleteSession(int64_t id, int64_t deleted_us) = 0;

  virtual WriterStats writer_stats() const = 0;
  // Opened with DatabaseOptions::read_only.
  virtual bool read_only() const { return false; }
  const std::string& path() const { return path_; }

 protected:
  Database(std::string path, int interrupted_on_open)
      : path_(std::move(path)), interrupted_on_open_(interrupted_on_open) {}

  const std::string path_;
  const int interrupted_on_open_;
};

// True for a postgresql:// or postgres:// URL (Database::Open's PostgreSQL backend).
bool IsPostgresUrl(const std::string& path);

}  // namespace democap::storage
