// Internal to storage/: the PostgreSQL backend of Database (a postgresql:// URL). Behaviour as
// documented in database.h; schema in pg_schema.cc, the writer in pg_writer.h.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "storage/database.h"
#include "storage/pg.h"

namespace democap::storage {
namespace internal {
class PgWriter;
}  // namespace internal

class PgDatabase final : public Database {
 public:
  static Result<std::unique_ptr<Database>> Open(const std::string& url,
                                                const DatabaseOptions& options);
  ~PgDatabase() override;

  Result<int64_t> CreateSession(const NewSession& session) override;
  Status FinishSession(int64_t id, SessionStatus status, int64_t ended_us,
                       const std::string& stats) override;
  Status UpsertAssembly(const std::string& name, const std::string& spec,
                        const std::string& content_hash) override;
  Status Flush() override;
  bool EnqueueFrame(FrameRecord frame) override;
  bool EnqueueInput(InputRecord input) override;
  bool EnqueueEvent(EventRecord event) override;
  Result<SessionRecord> GetSession(int64_t id) override;
  Result<std::vector<SessionRecord>> ListSessions(const SessionFilter& filter) override;
  Result<AssemblyRecord> GetAssembly(const std::string& name) override;
  Status ReadFrames(int64_t session, int64_t from_tick, int64_t to_tick,
                    const std::function<bool(const FrameRecord&)>& fn) override;
  Status ReadFramesByTime(int64_t session, int64_t from_time_us, int64_t to_time_us,
                          const std::function<bool(const FrameRecord&)>& fn) override;
  Status ReadEvents(int64_t session, const std::vector<int32_t>& kinds,
                    const std::function<bool(const EventRecord&)>& fn) override;
  Status QueryEvents(const EventQuery& query,
                     const std::function<bool(const QueriedEvent&)>& fn) override;
  Status ReadInputs(int64_t session, int64_t from_tick, int64_t to_tick,
                    const std::function<bool(const InputRecord&)>& fn) override;
  Status AddAudit(AuditRecord record) override;
  Result<std::vector<AuditRecord>> ListAudit(int64_t session, int limit,
                                             int64_t before_id = 0) override;
  Result<DeleteReport> DeleteSession(int64_t id, int64_t deleted_us) override;
  WriterStats writer_stats() const override;
  bool read_only() const override { return !writer_; }

 private:
  // A pooled read connection, returned to the pool when the lease goes.
  class Lease;

  // writer nullptr: open read-only (DatabaseOptions::read_only).
  PgDatabase(std::string url, std::string redacted, int interrupted_on_open,
             std::unique_ptr<internal::PgWriter> writer);
  static Result<std::unique_ptr<Database>> OpenReadOnly(const std::string& url,
                                                        const std::string& where, PGconn* conn);
  // kFailedPrecondition: `what` refused on a read-only open.
  Status ReadOnly(std::string_view what) const;
  Result<Lease> Acquire();
  void Release(internal::PgConn conn);
  // Streams the rows of `sql` on a pooled connection: row(result, 0) per row.
  Status Stream(std::string_view what, const std::string& sql, internal::PgParams params,
                const std::function<bool(const PGresult*, int)>& row);
  // Stream() over rows of `session`; kNotFound if there was none and the session does not
  // exist.
  Status StreamForSession(int64_t session, std::string_view what, const std::string& sql,
                          internal::PgParams params,
                          const std::function<bool(const PGresult*, int)>& row);

  const std::string url_;  // with its password, for new read connections
  const std::unique_ptr<internal::PgWriter> writer_;
  std::mutex mu_;
  std::vector<internal::PgConn> idle_;  // guarded by mu_
};

}  // namespace democap::storage
