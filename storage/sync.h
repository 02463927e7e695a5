// Stations sync to an archive (issue 18 item 3; docs/storage.md "Sync"): the finished sessions
// of a station's SQLite file are pushed to a PostgreSQL archive, each in one transaction,
// verified, then marked archived in the station's file. Used by `democap sync` (on demand) and
// by democap-server --archive (ArchiveSyncer, a background thread).
//
// - Which: status ended or interrupted, archived_us = 0, not deleted; by id.
// - Idempotent: the archive keys a synced session by (station, station's session id), unique;
//   one committed earlier but not marked (a crash between the archive's COMMIT and the mark) is
//   verified and marked, not pushed again.
// - Nothing half-visible: the session row, frames, inputs and events go in one PostgreSQL
//   transaction; a push cut anywhere (kill -9, network) rolls back whole and the next sync
//   pushes the session again from the start.
// - Verified: before COMMIT the archive's frames are read back in tick order and their count
//   and FrameDigest compared with the station's (and with its frame_count), as are the inputs'
//   and events' counts; a mismatch rolls back (kFailedPrecondition naming the session).
// - Never blocks the station's tick: it reads the station file on connections of its own (WAL:
//   the server's writer neither waits for them nor they for it) and writes there only the
//   one-row mark. The file need not be closed by its server: sync does not Open() a Database
//   on it (which would mark the server's live sessions interrupted).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "server/common/status.h"
#include "storage/database.h"

namespace democap::storage {

// FNV-1a 64 over a session's frames in tick order: per frame its tick and time_us (8 bytes
// each, little-endian), its data's length (8 bytes, little-endian) and its data.
class FrameDigest {
 public:
  void Add(int64_t tick, int64_t time_us, std::string_view data);
  void Add(const FrameRecord& f) { Add(f.tick, f.time_us, f.data); }
  uint64_t value() const { return hash_; }
  int64_t frames() const { return frames_; }
  int64_t bytes() const { return bytes_; }

 private:
  void Mix(const void* p, size_t n);
  uint64_t hash_ = 14695981039346656037ull;
  int64_t frames_ = 0, bytes_ = 0;
};

struct SyncedSession {
  int64_t station_id = 0;  // the session's id in the station's file
  int64_t archive_id = 0;  // its id in the archive
  int64_t frames = 0, inputs = 0, events = 0;
  int64_t bytes = 0;    // frame data
  uint64_t digest = 0;  // FrameDigest of its frames, equal on both sides
  bool found = false;   // already in the archive (an earlier push not marked): verified only
  double seconds = 0;   // wall time of its push, verification included
};

struct SyncOptions {
  // The archive's sessions.station: 1..200 bytes of UTF-8 (DefaultStationName()).
  std::string station{};
  // After each part of a session's frames is sent (about part_bytes), with the station's
  // session id and the frames sent so far: false abandons the push there as a crash would (the
  // connection closes, the archive rolls the transaction back) and SyncToArchive returns
  // kUnavailable. For stopping a background sync, and the tests' cut.
  std::function<bool(int64_t session, int64_t frames_sent)> on_frames{};
  // After each session is pushed (or found) and marked.
  std::function<void(const SyncedSession&)> on_session{};
  int64_t part_bytes = 4 << 20;
};

struct SyncReport {
  std::vector<SyncedSession> sessions{};  // pushed or found, and marked; by station id
  int64_t frames = 0, bytes = 0;
};

// Pushes every finished session of `station_db` (an SQLite file, which must exist; migrated to
// this build's schema if older) not yet archived to `archive_url` (postgresql://; its schema is
// created or migrated). Stops at the first error: the sessions marked before it stay marked.
// Errors: kUnavailable "<url without password>: cannot connect: <libpq's message>" naming host,
// port and cause for an archive down, unreachable or refusing the password (and for a
// connection lost midway); kInvalidArgument for a bad station name or URL; kIoError for a
// missing station file; kFailedPrecondition for a verification mismatch.
Result<SyncReport> SyncToArchive(const std::string& station_db, const std::string& archive_url,
                                 const SyncOptions& options);

// The host name (gethostname), "station" if it has none.
std::string DefaultStationName();

// democap-server --archive URL: SyncToArchive in a thread of its own, every interval_ms and
// whenever Wake()d (a session finished). A failed round is logged (one line, naming host and
// cause) and retried after a back-off doubling from 1 s to 60 s; the sessions wait in the
// station's file meanwhile, so a station that was offline catches up when the archive is back.
class ArchiveSyncer {
 public:
  struct Stats {
    int64_t rounds = 0, failed_rounds = 0, sessions = 0, frames = 0;
    std::string last_error{};  // of the last failed round; '' after a round that succeeded
  };

  ArchiveSyncer(std::string station_db, std::string archive_url, SyncOptions options,
                int interval_ms);
  // Stops: a push in flight is abandoned (rolled back; pushed again by the next sync).
  ~ArchiveSyncer();
  ArchiveSyncer(const ArchiveSyncer&) = delete;
  ArchiveSyncer& operator=(const ArchiveSyncer&) = delete;

  void Wake();
  Stats stats() const;

 private:
  void Loop();

  const std::string station_db_, archive_url_;
  SyncOptions options_;
  const int interval_ms_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false, woken_ = false;  // guarded by mu_
  Stats stats_;                        // guarded by mu_
  std::thread thread_;
};

}  // namespace democap::storage
