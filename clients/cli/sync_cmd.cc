// democap sync --db STATION.db --to postgresql://...: pushes a station's finished sessions to
// the PostgreSQL archive (storage/sync.h; docs/storage.md "Sync"). Runs where the station's
// file is, beside its running server or not; talks to no democap-server.
#include <signal.h>

#include <cstdio>
#include <cstdlib>

#include "clients/cli/cli_common.h"
#include "storage/database.h"
#include "storage/sync.h"

namespace democap::cli {

int RunSync(int argc, char** argv) {
  Flags f(
      "democap sync --db STATION.db --to postgresql://USER:PASSWORD@HOST:PORT/DB "
      "[--station NAME]",
      "Pushes the station's finished (ended or interrupted) sessions not yet archived to\n"
      "the PostgreSQL archive: each in one transaction, verified (frame count and digest)\n"
      "before the station's file marks it archived; pushed twice, stored once. Exit 1\n"
      "naming host and cause when the archive is down; run it again when it is back.");
  AddServerFlag(&f);  // unused: the global options parse everywhere
  f.Add("db", "FILE", "", "the station's SQLite file (its democap-server may be running)");
  f.Add("to", "URL", "", "the archive: postgresql://user:password@host:port/dbname");
  f.Add("station", "NAME", "", "this station's name in the archive (default: the host name)");
  if (int rc = ParseOrExit("sync", &f, argc, argv, 2); rc >= 0) return rc;
  if (!f.positionals().empty())
    return Fail("sync", "unexpected argument '" + f.positionals()[0] + "'"), kExitUsage;
  if (f.Get("db").empty()) return Fail("sync", "--db: missing (the station's file)"), kExitUsage;
  if (!storage::IsPostgresUrl(f.Get("to")))
    return Fail("sync", "--to: expected a postgresql:// URL, got '" + f.Get("to") + "'"),
           kExitUsage;
  storage::SyncOptions options;
  options.station = f.IsSet("station") ? f.Get("station") : storage::DefaultStationName();
  // Test hook (tests/e2e/archive_sync_test.cc): a kill -9 of this process midway through a
  // session's frames, after at least N of them were sent.
  if (const char* n = std::getenv("DEMOCAP_TEST_SYNC_KILL_AFTER_FRAMES")) {
    const long long after = std::atoll(n);
    options.part_bytes = 4 << 10;
    options.on_frames = [after](int64_t, int64_t sent) {
      if (sent >= after) {
        std::fflush(stdout);
        raise(SIGKILL);
      }
      return true;
    };
  }
  const bool json = f.GetBool("json");
  options.on_session = [json](const storage::SyncedSession& s) {
    if (json) {
      std::printf(
          "{\"station_session_id\":\"%lld\",\"archive_session_id\":\"%lld\",\"frames\":%lld,"
          "\"inputs\":%lld,\"events\":%lld,\"bytes\":%lld,\"digest\":\"%016llx\","
          "\"already_archived\":%s,\"seconds\":%.3f}\n",
          static_cast<long long>(s.station_id), static_cast<long long>(s.archive_id),
          static_cast<long long>(s.frames), static_cast<long long>(s.inputs),
          static_cast<long long>(s.events), static_cast<long long>(s.bytes),
          static_cast<unsigned long long>(s.digest), s.found ? "true" : "false", s.seconds);
    } else {
      std::printf(
          "session %lld -> archive %lld: %lld frames, %lld inputs, %lld events, digest "
          "%016llx%s, %.3f s\n",
          static_cast<long long>(s.station_id), static_cast<long long>(s.archive_id),
          static_cast<long long>(s.frames), static_cast<long long>(s.inputs),
          static_cast<long long>(s.events), static_cast<unsigned long long>(s.digest),
          s.found ? " (was there: verified)" : "", s.seconds);
    }
    std::fflush(stdout);
  };
  auto report = storage::SyncToArchive(f.Get("db"), f.Get("to"), options);
  if (!report.ok()) return Fail("sync", report.status().message());
  if (!json)
    std::printf("%zu session(s) archived as station '%s', %lld frames\n", report->sessions.size(),
                options.station.c_str(), static_cast<long long>(report->frames));
  return kExitOk;
}

}  // namespace democap::cli
