// The live sessions of a server and the way in and out of them: creation
// (stored first, then scheduled), lookup, ending (final tick, flush, stored
// status) and the read side of sessions kept in the database.
#pragma once

#include <map>
#include <memory>
#include <mutex>

#include "democap/v1/session.pb.h"
#include "server/common/status.h"
#include "server/core/catalog.h"
#include "server/core/session.h"
#include "server/core/tick_scheduler.h"
#include "storage/database.h"

namespace democap::core {

class SessionManager {
 public:
  // All four must outlive the manager. Sessions read `clock` (the scheduler's own, normally);
  // the stored created/ended times are its wall time.
  SessionManager(storage::Database* db, const Catalog* catalog, TickScheduler* scheduler,
                 SessionOptions options = {}, Clock* clock = Clock::Real());
  ~SessionManager();  // Shutdown()s

  // NOT_FOUND for an unknown assembly; INVALID_ARGUMENT for a bad tracker pose
  // or text field; RESOURCE_EXHAUSTED past SessionOptions' max_sessions or
  // tick budget; UNAVAILABLE once Shutdown() has begun.
  Result<democap::v1::Session> Create(const democap::v1::CreateSessionRequest& request);
  // A live robot run (server/rpc/robot_run.h): as Create, with `model`'s
  // scene instead of the catalog's, stored with robot_run_of and workcell.
  Result<democap::v1::Session> CreateRun(const democap::v1::CreateSessionRequest& request,
                                         std::shared_ptr<const AssemblyModel> model,
                                         const std::string& robot_run_of,
                                         const std::string& workcell);
  // A live session, or NOT_FOUND (unknown) / FAILED_PRECONDITION (no longer live).
  Result<std::shared_ptr<Session>> FindLive(const std::string& id);
  // Live or stored. NOT_FOUND / INVALID_ARGUMENT for a malformed id.
  Result<democap::v1::Session> Get(const std::string& id);
  Result<democap::v1::ListSessionsResponse> List(const democap::v1::ListSessionsRequest& request);
  // Runs the final tick, flushes storage and stores the status ENDED.
  // Ending an ended session returns it unchanged (idempotent).
  Result<democap::v1::Session> End(const std::string& id);
  // Ends every live session as INTERRUPTED, all frames flushed. Idempotent.
  void Shutdown();

  // What the server ticks now against its budget (admission's own figures).
  democap::v1::TickCapacity Capacity();

  const Catalog& catalog() const { return *catalog_; }
  storage::Database& db() { return *db_; }

  // FAILED_PRECONDITION naming both hashes when `session` (stored) was captured with another
  // content of its assembly than the catalog's now, unless `allow_changed`; OK when either hash
  // is unknown (a session stored before schema v3) or the catalog lacks the assembly (callers
  // judge that themselves). `what` says what would use it, e.g. "re-simulating it".
  Status CheckAssemblyUnchanged(const democap::v1::Session& session, bool allow_changed,
                                const std::string& what) const;
  // This build's version (CMake's PROJECT_VERSION), stored with every session.
  static const char* ServerVersion();

  // "42" -> 42; INVALID_ARGUMENT naming the field otherwise.
  static Result<int64_t> ParseId(const std::string& id, const char* field = "session_id");

 private:
  Result<democap::v1::Session> Start(const democap::v1::CreateSessionRequest& request,
                                     std::shared_ptr<const AssemblyModel> model,
                                     const std::string& robot_run_of, const std::string& workcell);
  Result<democap::v1::Session> Finish(const std::shared_ptr<Session>& session,
                                      storage::SessionStatus status);
  static democap::v1::Session ToProto(const storage::SessionRecord& r);
  // RESOURCE_EXHAUSTED when one more session of `model` would pass a limit.
  Status Admit(const AssemblyModel& model);          // mu_ held
  double CostMs(const std::string& assembly) const;  // mu_ held
  int Cores() const;                                 // options_.cores, else the machine's
  int TickCores() const;  // min(tick_threads, Cores()): the threads the budget counts
  // A live session's cost: its tick p99 once measured (remembered for its
  // assembly), else CostMs. mu_ held.
  double LiveCostMs(const Session& s, const democap::v1::TickStats& stats);
  democap::v1::TickCapacity CapacityLocked();           // mu_ held
  democap::v1::Session DescribeLive(const Session& s);  // mu_ held

  storage::Database* const db_;
  const Catalog* const catalog_;
  TickScheduler* const scheduler_;
  const SessionOptions options_;
  Clock* const clock_;

  std::mutex mu_;
  std::map<int64_t, std::shared_ptr<Session>> live_;  // guarded by mu_
  bool stopping_ = false;                             // guarded by mu_; set by Shutdown()
  std::map<std::string, double> measured_cost_ms_;    // guarded by mu_; per assembly
  std::mutex create_mu_;  // serialises Create()'s admission and insertion
  std::mutex finish_mu_;  // serialises Finish() so a session is stored as finished once
};

}  // namespace democap::core
