// Internal to storage/: the SQLite backend of Database (a file path). Behaviour as documented
// in database.h; the writer thread is writer.h, the read pool sqlite_readers.h, audit and
// delete audit.cc.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "storage/database.h"

namespace democap::storage {
namespace internal {
class Writer;
class ReaderPool;
}  // namespace internal

class SqliteDatabase final : public Database {
 public:
  static Result<std::unique_ptr<Database>> Open(const std::string& path,
                                                const DatabaseOptions& options);
  ~SqliteDatabase() override;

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

 private:
  SqliteDatabase(std::string path, int interrupted_on_open,
                 std::unique_ptr<internal::Writer> writer,
                 std::unique_ptr<internal::ReaderPool> readers);

  const std::unique_ptr<internal::Writer> writer_;
  const std::unique_ptr<internal::ReaderPool> readers_;
};

}  // namespace democap::storage
