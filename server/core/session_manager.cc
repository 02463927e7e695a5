#include "server/core/session_manager.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <thread>

#include "server/common/clock.h"
#include "server/common/input_text.h"
#include "server/core/hand_mapping.h"
#include "server/core/transforms.h"

namespace democap::core {
namespace {

google::protobuf::Timestamp ToTimestamp(int64_t us) {
  google::protobuf::Timestamp t;
  t.set_seconds(us / 1'000'000);
  t.set_nanos(static_cast<int32_t>(us % 1'000'000) * 1000);
  return t;
}

// google/protobuf/timestamp.proto's range: 0001-01-01T00:00:00Z to
// 9999-12-31T23:59:59.999999999Z, nanos in [0, 1e9).
Status CheckTimestamp(const google::protobuf::Timestamp& t, const char* field) {
  constexpr int64_t kMinSeconds = -62135596800, kMaxSeconds = 253402300799;
  if (t.seconds() < kMinSeconds || t.seconds() > kMaxSeconds)
    return InvalidArgument(std::string(field) + ".seconds: " + std::to_string(t.seconds()) +
                           " outside [" + std::to_string(kMinSeconds) + ", " +
                           std::to_string(kMaxSeconds) + "] (years 1 to 9999)");
  if (t.nanos() < 0 || t.nanos() > 999'999'999)
    return InvalidArgument(std::string(field) + ".nanos: " + std::to_string(t.nanos()) +
                           " outside [0, 999999999]");
  return Status::Ok();
}

// The scheduler's figures, the live sessions' late/rebased sums and the process's CPU and RSS.
democap::v1::TickLoad ToLoad(const TickScheduler::Load& l, int tick_threads) {
  democap::v1::TickLoad out;
  out.set_ticks(l.ticks);
  out.set_late_ticks(l.late_ticks);
  out.set_rebased(l.rebased);
  out.set_tick_cpu_ms_total(static_cast<double>(l.tick_cpu_ns) / 1e6);
  out.set_window_s(static_cast<double>(l.window_us) / 1e6);
  out.set_window_ticks(l.window_ticks);
  if (l.window_ticks > 0)
    out.set_window_cpu_per_tick_ms(static_cast<double>(l.window_cpu_ns) / 1e6 /
                                   static_cast<double>(l.window_ticks));
  if (l.window_us > 0 && tick_threads > 0)
    out.set_window_busy_fraction(static_cast<double>(l.window_cpu_ns) / 1e3 /
                                 (static_cast<double>(l.window_us) * tick_threads));
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  out.set_process_cpu_s(static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                        1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec));
  std::ifstream statm("/proc/self/statm");
  int64_t pages = 0, resident = 0;
  if (statm >> pages >> resident) out.set_rss_bytes(resident * sysconf(_SC_PAGESIZE));
  return out;
}

int64_t FromTimestamp(const google::protobuf::Timestamp& t) {
  return t.seconds() * 1'000'000 + t.nanos() / 1000;
}

}  // namespace

SessionManager::SessionManager(storage::Database* db, const Catalog* catalog,
                               TickScheduler* scheduler, SessionOptions options, Clock* clock)
    : db_(db), catalog_(catalog), scheduler_(scheduler), options_(options), clock_(clock) {}

SessionManager::~SessionManager() { Shutdown(); }

Result<int64_t> SessionManager::ParseId(const std::string& id, const char* field) {
  auto v = ParseSessionId(id, field);
  if (!v.ok()) return v.status();
  return static_cast<int64_t>(*v);
}

const char* SessionManager::ServerVersion() { return DEMOCAP_VERSION; }

Status SessionManager::CheckAssemblyUnchanged(const democap::v1::Session& session,
                                              bool allow_changed, const std::string& what) const {
  auto model = catalog_->Find(session.assembly());
  if (!model.ok() || session.assembly_hash().empty()) return Status::Ok();
  const std::string& now = (*model)->proto.content_hash();
  if (now.empty() || now == session.assembly_hash()) return Status::Ok();
  if (allow_changed) {
    SPDLOG_WARN("session {}: {} although assembly '{}' changed since ({} -> {}): as asked",
                session.id(), what, session.assembly(), session.assembly_hash(), now);
    return Status::Ok();
  }
  return FailedPrecondition("session " + session.id() + " was captured with assembly '" +
                            session.assembly() + "' of content hash " + session.assembly_hash() +
                            "; the catalog's '" + session.assembly() + "' now has content hash " +
                            now + " (its spec or meshes changed since), so " + what +
                            " would not replay the capture; set allow_changed_assembly "
                            "(democap --allow-changed) to go on anyway");
}

Result<democap::v1::Session> SessionManager::Create(const democap::v1::CreateSessionRequest& req) {
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.assembly(), "assembly"));
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.name(), "name"));
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.operator_(), "operator"));
  auto model = catalog_->Find(req.assembly());
  if (!model.ok()) return model.status();
  return Start(req, *model, "", "");
}

Result<democap::v1::Session> SessionManager::CreateRun(const democap::v1::CreateSessionRequest& req,
                                                       std::shared_ptr<const AssemblyModel> model,
                                                       const std::string& robot_run_of,
                                                       const std::string& workcell) {
  return Start(req, std::move(model), robot_run_of, workcell);
}

Result<democap::v1::Session> SessionManager::Start(const democap::v1::CreateSessionRequest& req,
                                                   std::shared_ptr<const AssemblyModel> model,
                                                   const std::string& robot_run_of,
                                                   const std::string& workcell) {
  SessionInfo info;
  info.assembly = model->name;
  info.robot_run_of = robot_run_of;
  info.workcell = workcell;
  info.name = req.name();
  info.operator_name = req.operator_();
  info.created_us = clock_->WallUs();
  info.assembly_hash = model->proto.content_hash();
  info.server_version = ServerVersion();
  info.mates_total = model->proto.mates_size();
  if (req.has_tracker_to_world()) {
    const auto& q = req.tracker_to_world().orientation();
    const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
    const auto& p = req.tracker_to_world().position_m();
    if (!std::isfinite(p.x() + p.y() + p.z()) || std::abs(p.x()) > 100 || std::abs(p.y()) > 100 ||
        std::abs(p.z()) > 100)
      return InvalidArgument("tracker_to_world.position_m: not finite or beyond 100 m");
    if (!std::isfinite(n) || std::abs(n - 1) > 1e-3)
      return InvalidArgument("tracker_to_world.orientation: not a unit quaternion");
    info.tracker_to_world = req.tracker_to_world();
  } else {
    info.tracker_to_world.mutable_orientation()->set_w(1);
    info.tracker_to_world.mutable_position_m();
  }
  if (req.has_hand_mapping()) {
    auto mapping = ResolveHandMapping(req.hand_mapping(), "hand_mapping.");
    if (!mapping.ok()) return mapping.status();
    info.hand_mapping = *mapping;
  }
  // Admission and insertion under create_mu_: two creations cannot both
  // pass a limit that only one fits.
  std::lock_guard create_lock(create_mu_);
  {
    std::lock_guard lock(mu_);
    DEMOCAP_RETURN_IF_ERROR(Admit(*model));
  }
  storage::NewSession ns;
  ns.assembly = info.assembly;
  ns.name = info.name;
  ns.operator_name = info.operator_name;
  ns.created_us = info.created_us;
  democap::v1::CreateSessionRequest settings = req;
  settings.set_assembly(info.assembly);
  *settings.mutable_tracker_to_world() = info.tracker_to_world;
  if (info.hand_mapping) *settings.mutable_hand_mapping() = *info.hand_mapping;
  ns.settings = settings.SerializeAsString();
  ns.robot_run_of = robot_run_of;
  ns.workcell = workcell;
  ns.assembly_hash = info.assembly_hash;
  ns.server_version = info.server_version;
  ns.mates_total = info.mates_total;
  auto id = db_->CreateSession(ns);
  if (!id.ok()) return id.status();
  info.id = *id;
  auto session = std::make_shared<Session>(info, std::move(model), db_, options_, clock_);
  {
    std::lock_guard lock(mu_);
    if (stopping_) {
      // The row stays live if this fails; the next Database::Open marks it interrupted.
      if (Status failed =
              db_->FinishSession(info.id, storage::SessionStatus::kFailed, clock_->WallUs(), "");
          !failed.ok())
        SPDLOG_ERROR("session {}: could not store it as failed: {}", info.id, failed.ToString());
      return Unavailable("the server is shutting down");
    }
    live_[info.id] = session;
  }
  scheduler_->Add(session);
  SPDLOG_INFO("session {} created (assembly {}, operator '{}')", info.id, info.assembly,
              info.operator_name);
  return session->Describe();
}

int SessionManager::Cores() const {
  return options_.cores > 0 ? options_.cores
                            : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

int SessionManager::TickCores() const { return std::min(options_.tick_threads, Cores()); }

double SessionManager::CostMs(const std::string& assembly) const {
  if (auto it = measured_cost_ms_.find(assembly); it != measured_cost_ms_.end()) return it->second;
  return assembly == kHandsOnlyAssembly ? options_.hands_only_cost_ms : options_.physics_cost_ms;
}

double SessionManager::LiveCostMs(const Session& s, const democap::v1::TickStats& st) {
  constexpr int64_t kMeasuredAfterTicks = 50;
  if (st.ticks() < kMeasuredAfterTicks) return CostMs(s.info().assembly);
  measured_cost_ms_[s.info().assembly] = st.tick_cpu_p99_ms();
  return st.tick_cpu_p99_ms();
}

democap::v1::TickCapacity SessionManager::CapacityLocked() {
  democap::v1::TickCapacity c;
  c.set_budget_ms(options_.tick_budget_fraction * TickCores() * 20.0);
  c.set_max_sessions(options_.max_sessions);
  c.set_tick_threads(options_.tick_threads);
  c.set_physics_estimate_ms(options_.physics_cost_ms);
  democap::v1::TickLoad load = ToLoad(scheduler_->GetLoad(), options_.tick_threads);
  for (const auto& [id, s] : live_) {
    if (s->finished()) continue;
    const democap::v1::TickStats st = s->Stats();
    c.set_live_sessions(c.live_sessions() + 1);
    c.set_used_ms(c.used_ms() + LiveCostMs(*s, st));
    load.set_live_late_ticks(load.live_late_ticks() + st.late_ticks());
    load.set_live_rebased(load.live_rebased() + st.rebased());
  }
  *c.mutable_load() = std::move(load);
  double next_ms = 0;
  for (const auto& model : catalog_->All())
    if (model->name != kHandsOnlyAssembly) next_ms = std::max(next_ms, CostMs(model->name));
  c.set_physics_next_ms(next_ms > 0 ? next_ms : options_.physics_cost_ms);
  const bool room = options_.max_sessions <= 0 || c.live_sessions() < options_.max_sessions;
  const bool budget = c.budget_ms() <= 0 || c.used_ms() + c.physics_next_ms() <= c.budget_ms();
  c.set_admits_physics(room && budget);
  return c;
}

democap::v1::TickCapacity SessionManager::Capacity() {
  std::lock_guard lock(mu_);
  return CapacityLocked();
}

democap::v1::Session SessionManager::DescribeLive(const Session& s) {
  democap::v1::Session d = s.Describe();
  if (d.status() == democap::v1::SESSION_STATUS_LIVE)
    d.set_tick_cost_ms(LiveCostMs(s, d.tick_stats()));
  return d;
}

Status SessionManager::Admit(const AssemblyModel& model) {
  const democap::v1::TickCapacity c = CapacityLocked();
  const int live = c.live_sessions();
  const double load_ms = c.used_ms();
  if (options_.max_sessions > 0 && live >= options_.max_sessions) {
    return ResourceExhausted("sessions: " + std::to_string(live) +
                             " live, the server's limit (--max-sessions " +
                             std::to_string(options_.max_sessions) + ")");
  }
  const double budget_ms = c.budget_ms();
  const double need_ms = CostMs(model.name);
  if (budget_ms > 0 && load_ms + need_ms > budget_ms) {  // --tick-budget 0: no budget
    char m[360];
    std::snprintf(m, sizeof m,
                  "tick budget: %d live sessions use %.2f ms of tick CPU of the %.2f ms per 20 ms "
                  "tick (min(--tick-threads %d, %d cores) x 20 ms x %.2f); a '%s' session needs "
                  "~%.2f ms more",
                  live, load_ms, budget_ms, options_.tick_threads, Cores(),
                  options_.tick_budget_fraction, model.name.c_str(), need_ms);
    return ResourceExhausted(m);
  }
  return Status::Ok();
}

Result<std::shared_ptr<Session>> SessionManager::FindLive(const std::string& id) {
  auto n = ParseId(id);
  if (!n.ok()) return n.status();
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(*n);
    if (it != live_.end() && !it->second->finished()) return it->second;
  }
  auto rec = db_->GetSession(*n);
  if (!rec.ok()) return NotFound("session " + id + " does not exist");
  // Stored live but not (or no longer) ticking here: being created (the row
  // is written before the session is scheduled) or finishing. Transient.
  if (ToProto(*rec).status() == democap::v1::SESSION_STATUS_LIVE)
    return Unavailable("session " + id +
                       " is starting or ending (stored live, not ticking); retry");
  return FailedPrecondition("session " + id + " is not live (status " +
                            democap::v1::SessionStatus_Name(ToProto(*rec).status()) + ")");
}

Result<democap::v1::Session> SessionManager::Get(const std::string& id) {
  auto n = ParseId(id);
  if (!n.ok()) return n.status();
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(*n);
    if (it != live_.end()) return DescribeLive(*it->second);
  }
  auto rec = db_->GetSession(*n);
  if (!rec.ok()) {
    if (rec.status().code() == Code::kNotFound)
      return NotFound("session " + id + " does not exist");
    return rec.status();
  }
  return ToProto(*rec);
}

Result<democap::v1::ListSessionsResponse> SessionManager::List(
    const democap::v1::ListSessionsRequest& req) {
  storage::SessionFilter f;
  if (req.status() != democap::v1::SESSION_STATUS_UNSPECIFIED) {
    if (!democap::v1::SessionStatus_IsValid(req.status()))
      return InvalidArgument("status: unknown value " + std::to_string(req.status()));
    f.status = static_cast<storage::SessionStatus>(req.status());
  }
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.assembly(), "assembly"));
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.operator_(), "operator"));
  f.assembly = req.assembly();
  f.operator_name = req.operator_();
  if (req.has_created_after()) {
    DEMOCAP_RETURN_IF_ERROR(CheckTimestamp(req.created_after(), "created_after"));
    f.created_after_us = FromTimestamp(req.created_after());
  }
  if (req.has_created_before()) {
    DEMOCAP_RETURN_IF_ERROR(CheckTimestamp(req.created_before(), "created_before"));
    f.created_before_us = FromTimestamp(req.created_before());
  }
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.assembly_hash(), "assembly_hash"));
  f.assembly_hash = req.assembly_hash();
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.station(), "station"));
  f.station = req.station();
  f.complete = req.complete();
  f.include_deleted = req.include_deleted();
  if (req.min_mates_assembled() < 0)
    return InvalidArgument("min_mates_assembled: " + std::to_string(req.min_mates_assembled()) +
                           " < 0");
  f.min_mates_assembled = req.min_mates_assembled();
  // Duration is frames x 20 ms (the tick), so that it is a column the writer keeps, not a
  // difference of wall times that an interrupted session lacks.
  constexpr double kMaxDurationS = 1e9;
  for (auto [v, name] : {std::pair{req.min_duration_s(), "min_duration_s"},
                         std::pair{req.max_duration_s(), "max_duration_s"}})
    if (!std::isfinite(v) || v < 0 || v > kMaxDurationS)
      return InvalidArgument(std::string(name) + ": " + std::to_string(v) +
                             " is not a duration in [0, 1e9] s");
  if (req.max_duration_s() > 0 && req.max_duration_s() < req.min_duration_s())
    return InvalidArgument("max_duration_s: " + std::to_string(req.max_duration_s()) +
                           " < min_duration_s " + std::to_string(req.min_duration_s()));
  f.min_frames = static_cast<int64_t>(std::ceil(req.min_duration_s() * 50 - 1e-9));
  f.max_frames =
      req.max_duration_s() > 0
          ? std::max<int64_t>(1, static_cast<int64_t>(std::floor(req.max_duration_s() * 50 + 1e-9)))
          : 0;
  if (req.page_size() < 0 || req.page_size() > 1000)
    return InvalidArgument("page_size: " + std::to_string(req.page_size()) + " outside [0, 1000]");
  f.limit = req.page_size() == 0 ? 50 : req.page_size();
  if (!req.page_token().empty()) {
    auto before = ParseId(req.page_token(), "page_token");
    if (!before.ok()) return before.status();
    f.before_id = *before;
  }
  auto rows = db_->ListSessions(f);
  if (!rows.ok()) return rows.status();
  democap::v1::ListSessionsResponse resp;
  for (const auto& r : *rows) {
    democap::v1::Session s = ToProto(r);
    {
      std::lock_guard lock(mu_);
      auto it = live_.find(r.id);
      if (it != live_.end()) s = DescribeLive(*it->second);
    }
    *resp.add_sessions() = std::move(s);
  }
  *resp.mutable_capacity() = Capacity();
  if (static_cast<int>(rows->size()) == f.limit && !rows->empty())
    resp.set_next_page_token(std::to_string(rows->back().id));
  return resp;
}

Result<democap::v1::Session> SessionManager::End(const std::string& id) {
  auto n = ParseId(id);
  if (!n.ok()) return n.status();
  std::shared_ptr<Session> session;
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(*n);
    if (it != live_.end()) session = it->second;
  }
  if (!session) return Get(id);  // already ended (or NOT_FOUND)
  return Finish(session, storage::SessionStatus::kEnded);
}

Result<democap::v1::Session> SessionManager::Finish(const std::shared_ptr<Session>& session,
                                                    storage::SessionStatus status) {
  session->RequestEnd(status);
  session->WaitFinished();
  std::lock_guard finish_lock(finish_mu_);
  {
    std::lock_guard lock(mu_);
    if (!live_.count(session->id()))
      return Get(session->id_string());  // finished by another caller
  }
  // Flush reports the first write error of any session since the last flush;
  // it is logged, and this session's end is stored all the same.
  if (Status flushed = db_->Flush(); !flushed.ok())
    SPDLOG_ERROR("session {}: storage reported: {}", session->id(), flushed.ToString());
  const auto stats = session->Stats();
  DEMOCAP_RETURN_IF_ERROR(db_->FinishSession(session->id(), session->final_status(),
                                             clock_->WallUs(), stats.SerializeAsString()));
  {
    std::lock_guard lock(mu_);
    live_.erase(session->id());
  }
  SPDLOG_INFO("session {} finished: {} ticks, {} late, p99 lateness {:.2f} ms", session->id(),
              stats.ticks(), stats.late_ticks(), stats.lateness_p99_ms());
  return Get(session->id_string());
}

void SessionManager::Shutdown() {
  std::vector<std::shared_ptr<Session>> sessions;
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    for (auto& [id, s] : live_) sessions.push_back(s);
  }
  for (auto& s : sessions) s->RequestEnd(storage::SessionStatus::kInterrupted);
  for (auto& s : sessions) {
    auto r = Finish(s, storage::SessionStatus::kInterrupted);
    if (!r.ok())
      SPDLOG_ERROR("session {}: could not store its end: {}", s->id(), r.status().ToString());
  }
}

democap::v1::Session SessionManager::ToProto(const storage::SessionRecord& r) {
  democap::v1::Session s;
  s.set_id(std::to_string(r.id));
  s.set_assembly(r.assembly);
  s.set_name(r.name);
  s.set_operator_(r.operator_name);
  s.set_status(static_cast<democap::v1::SessionStatus>(r.status));
  *s.mutable_created() = ToTimestamp(r.created_us);
  if (r.ended_us) *s.mutable_ended() = ToTimestamp(r.ended_us);
  s.set_frame_count(r.frame_count);
  if (r.deleted_us) *s.mutable_deleted() = ToTimestamp(r.deleted_us);
  s.set_resimulated_from(r.resimulated_from);
  s.set_robot_run_of(r.robot_run_of);
  s.set_workcell(r.workcell);
  s.set_assembly_hash(r.assembly_hash);
  s.set_server_version(r.server_version);
  s.set_mates_assembled(static_cast<int32_t>(r.mates_assembled));
  s.set_mates_total(static_cast<int32_t>(r.mates_total));
  s.set_station(r.station);
  if (r.station_session_id) s.set_station_session_id(std::to_string(r.station_session_id));
  democap::v1::CreateSessionRequest settings;
  if (settings.ParseFromString(r.settings)) {
    *s.mutable_tracker_to_world() = settings.tracker_to_world();
    if (settings.has_hand_mapping()) *s.mutable_hand_mapping() = settings.hand_mapping();
  }
  if (!r.stats.empty()) s.mutable_tick_stats()->ParseFromString(r.stats);
  return s;
}

}  // namespace democap::core
