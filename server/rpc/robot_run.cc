#include "server/rpc/robot_run.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <sstream>
#include <thread>

#include "server/assembly/mate_condition.h"
#include "server/common/clock.h"
#include "server/core/transforms.h"
#include "server/robot/compile.h"
#include "server/rpc/robot_run_internal.h"
#include "server/scene/physics_scene.h"
#include "server/scene/scene_robots.h"

namespace democap::rpc {
namespace {

namespace v1 = democap::v1;

// After the programs end, the scene runs this many ticks more (a released
// part settles; its events are recorded).
constexpr int kSettleTicks = 25;

template <typename Fn>
Status EnqueueWithRetry(Fn&& enqueue) {
  for (int i = 0; i < 10'000; ++i) {
    if (enqueue()) return Status::Ok();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ResourceExhausted("storage queue stayed full for 10 s");
}

Status CheckRequest(const v1::RunRobotProgramRequest& req) {
  if (!std::isfinite(req.mate_radius_m()) || req.mate_radius_m() < 0 || req.mate_radius_m() > 0.1)
    return InvalidArgument("mate_radius_m: " + std::to_string(req.mate_radius_m()) +
                           " outside [0, 0.1] m (0: the assembly file's)");
  if (!std::isfinite(req.mate_angle_deg()) || req.mate_angle_deg() < 0 ||
      req.mate_angle_deg() > 180)
    return InvalidArgument("mate_angle_deg: " + std::to_string(req.mate_angle_deg()) +
                           " outside [0, 180] deg (0: the assembly file's)");
  return Status::Ok();
}

}  // namespace

std::map<int, InsertionReference> InsertionReferences(
    const v1::AssemblyPlan& plan,
    const std::function<Result<Eigen::Isometry3d>(const std::string&, int64_t)>& poses) {
  std::map<int, InsertionReference> out;
  for (const v1::PlanStepRecord& step : plan.steps()) {
    const bool threaded = step.screws_size() > 0;
    const std::string& mating = threaded ? step.part_a() : step.mating_part();
    auto a = threaded ? poses(mating, step.screws(0).start_tick())
                      : poses(mating, std::max<int64_t>(0, step.assembled_tick() - 1));
    auto b = poses(step.moving_part(), threaded ? robot::ThreadedKitTick(plan, step.index(), poses)
                                                : step.grasp().tick());
    if (a.ok() && b.ok())
      out[step.index()] = InsertionReference{mating, step.moving_part(), *a, *b};
  }
  return out;
}

Status OffsetFineSegment(const robot::WorkcellModel& cell, const v1::FineSegmentOffset& offset,
                         v1::RobotProgram* program) {
  const Eigen::Vector3d d = core::ToEigen(offset.offset_m());
  if (!d.allFinite() || d.norm() > 0.05)
    return InvalidArgument("test_offset.offset_m: |offset| must be finite and at most 0.05 m");
  for (int t = 0; t < program->robots_size(); ++t) {
    v1::RobotTrack* track = program->mutable_robots(t);
    int64_t first = -1, last = -1;
    for (const auto& s : track->segments()) {
      if (s.step() != offset.step()) continue;
      if (s.kind() == v1::SEGMENT_KIND_FINE && first < 0) first = s.first_sample();
      if (s.kind() == v1::SEGMENT_KIND_DEPART && first >= 0) last = s.last_sample();
    }
    if (first < 0 || last < first) continue;
    const robot::RobotKinematics* kin = nullptr;
    for (const auto& r : cell.robots)
      if (r.name() == track->robot()) kin = &r;
    if (!kin) return InvalidArgument("test_offset: robot " + track->robot() + " not in the cell");
    const int64_t n = last - first + 1;
    const int64_t ramp = std::max<int64_t>(1, std::min<int64_t>(50, n / 4));
    auto joints = [&](int64_t k) {
      const auto& p = track->samples(static_cast<int>(k)).position();
      return Eigen::VectorXd(
          Eigen::Map<const Eigen::VectorXd>(p.data(), static_cast<Eigen::Index>(p.size())));
    };
    Eigen::VectorXd seed = joints(first);
    for (int64_t k = first; k <= last; ++k) {
      const double w =
          std::min({1.0, static_cast<double>(k - first + 1) / static_cast<double>(ramp),
                    static_cast<double>(last - k) / static_cast<double>(ramp)});
      Eigen::Isometry3d T = kin->Fk(joints(k));
      T.translation() += w * d;
      robot::IkOptions o;
      o.time_budget_s = 0.05;
      auto q = kin->Ik(T, seed, o);
      if (!q.ok())
        return FailedPrecondition("test_offset: step " + std::to_string(offset.step()) +
                                  " sample " + std::to_string(k) + ": " + q.status().message());
      seed = *q;
      auto* pos = track->mutable_samples(static_cast<int>(k))->mutable_position();
      for (int j = 0; j < pos->size(); ++j) pos->Set(j, (*q)[j]);
    }
    for (int64_t k = std::max<int64_t>(1, first); k <= last + 1 && k < track->samples_size(); ++k) {
      auto* s = track->mutable_samples(static_cast<int>(k));
      const auto& prev = track->samples(static_cast<int>(k - 1)).position();
      for (int j = 0; j < s->position_size(); ++j)
        s->set_velocity(j, (s->position(j) - prev[j]) / program->control_cycle_s());
    }
    return Status::Ok();
  }
  return InvalidArgument("test_offset.step: " + std::to_string(offset.step()) +
                         " has no FINE segment followed by a DEPART in any track");
}

Result<v1::RobotRunReport> RunStoredProgram(core::SessionManager* m,
                                            const robot::WorkcellCatalog& cells,
                                            const v1::RunRobotProgramRequest& req) {
  DEMOCAP_RETURN_IF_ERROR(CheckRequest(req));
  const auto t0 = std::chrono::steady_clock::now();
  v1::CompileRobotProgramRequest creq;
  creq.set_session_id(req.session_id());
  creq.set_workcell(req.workcell());
  *creq.mutable_options() = req.options();
  auto compiled = CompileStored(m, cells, creq);
  if (!compiled.ok()) return compiled.status();
  if (req.has_test_offset())
    DEMOCAP_RETURN_IF_ERROR(
        OffsetFineSegment(*compiled->cell, req.test_offset(), &compiled->program));
  const auto t1 = std::chrono::steady_clock::now();

  auto source = m->catalog().Find(compiled->program.assembly());
  if (!source.ok()) return source.status();
  const auto* physics = dynamic_cast<const scene::PhysicsAssemblyModel*>(source->get());
  if (!physics)
    return FailedPrecondition("assembly " + compiled->program.assembly() +
                              " has no physical scene to run a robot in");
  scene::PhysicsOptions options;
  options.overrides.radius_m = req.mate_radius_m();
  options.overrides.theta1_deg = options.overrides.theta2_deg = req.mate_angle_deg();
  auto run = MakeRunModel(*physics, *compiled->cell, compiled->program, compiled->plan,
                          compiled->insertions, options);
  if (!run.ok()) return run.status();
  int64_t samples = 0;
  for (const auto& t : compiled->program.robots())
    samples = std::max<int64_t>(samples, t.samples_size());
  // Enough for every wait the controller adds (a gripper instruction costs
  // at most ~20 ticks), and then some.
  const int64_t max_ticks = samples / (*run)->robots->cycles_per_tick + 2000;
  const auto model = std::make_shared<const RunAssemblyModel>(**source, std::move(run).value(),
                                                              std::move(compiled->plan));
  RunObserver& observer = model->observer();

  const std::string robot_run_of = compiled->program.session_id();
  const std::string workcell = compiled->cell->spec.name();
  v1::CreateSessionRequest settings;
  settings.set_assembly(compiled->program.assembly());
  settings.set_name("robot run of " + robot_run_of + " in " + workcell);
  int64_t id = 0;
  if (req.realtime()) {
    // A live session on the tick scheduler: viewers subscribe as to any.
    auto created = m->CreateRun(settings, model, robot_run_of, workcell);
    if (!created.ok()) return created.status();
    id = std::stoll(created->id());
    while (observer.ticks() < max_ticks &&
           !(observer.done() && observer.ticks() > observer.done_at() + kSettleTicks))
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    auto ended = m->End(created->id());
    if (!ended.ok()) return ended.status();
  } else {
    storage::NewSession ns;
    ns.assembly = settings.assembly();
    ns.name = settings.name();
    ns.created_us = WallNowUs();
    ns.robot_run_of = robot_run_of;
    ns.workcell = workcell;
    ns.settings = settings.SerializeAsString();
    auto created = m->db().CreateSession(ns);
    if (!created.ok()) return created.status();
    id = *created;
    const auto scene = model->NewScene();
    Status failure;
    for (int64_t tick = 0; tick < max_ticks && failure.ok(); ++tick) {
      v1::Frame frame;
      frame.set_tick(tick);
      frame.set_time_us(tick * kTickUs);
      frame.set_wall_time_us(WallNowUs());
      scene->Step({}, &frame);
      const bool last = observer.done() && tick >= observer.done_at() + kSettleTicks;
      if (last) {
        auto* e = frame.add_events();
        e->set_tick(tick);
        e->set_kind(v1::EVENT_KIND_SESSION_ENDED);
      }
      std::string data = frame.SerializeAsString();
      failure = EnqueueWithRetry([&] {
        return m->db().EnqueueFrame(storage::FrameRecord{id, tick, frame.time_us(), data});
      });
      for (const auto& e : frame.events()) {
        if (!failure.ok()) break;
        failure = EnqueueWithRetry([&] {
          return m->db().EnqueueEvent(storage::EventRecord{id, tick, static_cast<int32_t>(e.kind()),
                                                           e.SerializeAsString(),
                                                           frame.wall_time_us(), e.mate()});
        });
      }
      if (last) break;
    }
    if (failure.ok()) failure = m->db().Flush();
    const Status finished = m->db().FinishSession(
        id, failure.ok() ? storage::SessionStatus::kEnded : storage::SessionStatus::kFailed,
        WallNowUs(), "");
    if (!failure.ok()) return failure;
    DEMOCAP_RETURN_IF_ERROR(finished);
  }
  const auto t2 = std::chrono::steady_clock::now();

  v1::RobotRunReport report = observer.Report();
  report.set_session_id(std::to_string(id));
  report.set_robot_run_of(compiled->program.session_id());
  report.set_workcell(compiled->cell->spec.name());
  report.set_program_samples(samples);
  report.set_compile_wall_s(std::chrono::duration<double>(t1 - t0).count());
  report.set_run_wall_s(std::chrono::duration<double>(t2 - t1).count());
  if (!observer.done())
    for (auto& s : *report.mutable_steps())
      if (s.outcome() != v1::RUN_STEP_OUTCOME_ASSEMBLED)
        s.set_detail(s.detail() + "; the program did not finish within " +
                     std::to_string(max_ticks) + " ticks");
  SPDLOG_INFO(
      "robot run {} of session {} in {}: {} ticks, {} of {} steps assembled, {} collisions", id,
      report.robot_run_of(), report.workcell(), report.ticks(),
      std::count_if(report.steps().begin(), report.steps().end(),
                    [](const auto& s) { return s.outcome() == v1::RUN_STEP_OUTCOME_ASSEMBLED; }),
      report.steps_size(), report.collisions_size());
  return report;
}

}  // namespace democap::rpc
