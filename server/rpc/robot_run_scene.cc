#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "server/assembly/mate_condition.h"
#include "server/core/transforms.h"
#include "server/rpc/robot_run_internal.h"
#include "server/scene/scene_events.h"

namespace democap::rpc {
namespace {

namespace v1 = democap::v1;

std::string Mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", m * 1000);
  return buf;
}

std::string Deg(double d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f deg", d);
  return buf;
}

// Robot r's insertions: per step with a reference, the last FINE segment
// after the gripper closed (the motion into the mate) through the DEPART
// after it (after the SCREW of a threaded step).
void AddInsertions(const scene::PhysicsAssemblyModel& model, const v1::AssemblyPlan& plan,
                   const std::map<int, InsertionReference>& refs,
                   const Eigen::Isometry3d& T_world_cell, scene::SceneRobotModel* r) {
  const v1::RobotTrack& track = *r->track;
  auto tcp = [&](int64_t k) {
    const auto& p = track.samples(static_cast<int>(k)).position();
    return T_world_cell * r->kinematics->Fk(Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(
                              p.data(), static_cast<Eigen::Index>(p.size()))));
  };
  auto instance = [&](const std::string& name) {
    for (size_t i = 0; i < model.instances.size(); ++i)
      if (model.instances[i].name == name) return static_cast<int>(i);
    return -1;
  };
  for (const v1::PlanStepRecord& step : plan.steps()) {
    const auto ref = refs.find(step.index());
    if (ref == refs.end()) continue;
    scene::InsertionModel in;
    in.step = step.index();
    for (size_t mi = 0; mi < model.mates.size(); ++mi)
      if (model.mates[mi].spec.name() == step.mate()) in.mate = static_cast<int>(mi);
    in.part_a = instance(ref->second.mating_part);
    in.part_b = instance(ref->second.moving_part);
    if (in.mate < 0 || in.part_a < 0 || in.part_b < 0) continue;
    const v1::Instruction* close = nullptr;
    for (const v1::Instruction& i : track.instructions())
      if (!close && i.step() == step.index() && i.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE)
        close = &i;
    if (!close) continue;
    const v1::ProgramSegment *fine = nullptr, *depart = nullptr;
    for (const v1::ProgramSegment& s : track.segments()) {
      if (s.step() != step.index() || s.first_sample() < close->sample()) continue;
      if (s.kind() == v1::SEGMENT_KIND_FINE) fine = &s;
      if (fine && s.kind() == v1::SEGMENT_KIND_DEPART) {
        depart = &s;
        break;
      }
    }
    if (!fine || !depart || fine->last_sample() <= fine->first_sample()) continue;
    in.T_world_a_compiled = ref->second.T_world_mating;
    in.T_tcp_b_compiled = tcp(close->sample()).inverse() * ref->second.T_world_moving_at_grasp;
    in.first = fine->first_sample();
    in.full = fine->last_sample();
    const Eigen::Vector3d start = tcp(in.first).translation();
    for (int64_t k = in.first + 1; k < fine->last_sample(); ++k)
      if ((tcp(k).translation() - start).norm() >= scene::kInsertionRampM) {
        in.full = k;
        break;
      }
    in.release = depart->first_sample();
    in.last = depart->last_sample();
    r->insertions.push_back(in);
  }
}

}  // namespace

Result<std::unique_ptr<RunModel>> MakeRunModel(const scene::PhysicsAssemblyModel& source,
                                               const robot::WorkcellModel& cell,
                                               const v1::RobotProgram& program,
                                               const v1::AssemblyPlan& plan,
                                               const std::map<int, InsertionReference>& insertions,
                                               scene::PhysicsOptions options) {
  auto run = std::make_unique<RunModel>(RunModel{source, nullptr, options});
  TableGeometry& table = run->assembly.environment.table;
  const auto& half = cell.spec.table_half_extents_m();
  if (half.x() > 0 && half.y() > 0 && half.z() > 0) {
    table.width_m = 2 * half.x();
    table.thickness_m = 2 * half.y();
    table.depth_m = 2 * half.z();
  }
  const Eigen::AlignedBox3d box(
      Eigen::Vector3d(-table.width_m / 2, -table.thickness_m, -table.depth_m / 2),
      Eigen::Vector3d(table.width_m / 2, 0, table.depth_m / 2));
  auto robots = scene::MakeRobotSceneModel(cell, program, box);
  if (!robots.ok()) return robots.status();
  run->robots = std::move(robots).value();
  for (scene::SceneRobotModel& r : run->robots->robots)
    AddInsertions(run->assembly, plan, insertions, run->robots->T_world_cell, &r);
  run->options.substeps = run->robots->cycles_per_tick;
  return run;
}

RunObserver::RunObserver(const RunModel& run, const v1::AssemblyPlan& plan)
    : run_(run), plan_(plan) {
  const auto& robots = run_.robots->robots;
  segment_steps_.resize(robots.size());
  for (size_t r = 0; r < robots.size(); ++r)
    for (int k = 0; k < robots[r].track->segments_size(); ++k)
      segment_steps_[r].emplace_back(robots[r].track->segments(k).first_sample(), k);
  for (const auto& step : plan_.steps()) {
    StepWatch w;
    for (size_t mi = 0; mi < run_.assembly.mates.size(); ++mi)
      if (run_.assembly.mates[mi].spec.name() == step.mate()) w.mate = static_cast<int>(mi);
    // The robot that executes the step: not one holding still, nor one
    // clearing for it (a hand-over's move home: GROSS with no plan step).
    for (size_t r = 0; r < robots.size() && w.robot < 0; ++r)
      for (const auto& s : robots[r].track->segments())
        if (s.step() == step.index() && s.kind() != v1::SEGMENT_KIND_WAIT &&
            !(s.kind() == v1::SEGMENT_KIND_GROSS && s.plan_step() == v1::PLAN_STEP_UNSPECIFIED)) {
          w.robot = static_cast<int>(r);
          break;
        }
    steps_.push_back(w);
  }
  if (robots.size() >= 2) pairs_ = std::make_unique<scene::RobotPairContacts>(*run_.robots);
}

// The robots against each other at every control cycle of this tick: one
// collision per episode of a pair of bodies touching. Its robot is the one
// executing a step (the first when both or neither do).
void RunObserver::ObserveRobotPairs(const scene::SceneState& state,
                                    const scene::SceneRobots& robots,
                                    const std::vector<int>& active, int64_t tick) {
  if (!pairs_) return;
  std::map<std::tuple<int, int, int, int>, int> now;
  for (scene::RobotRobotContact c : pairs_->CheckTick(robots)) {
    if (active[static_cast<size_t>(c.robot)] < 0 && active[static_cast<size_t>(c.other)] >= 0) {
      std::swap(c.robot, c.other);
      std::swap(c.body, c.other_body);
    }
    const auto key = std::make_tuple(c.robot, c.body, c.other, c.other_body);
    auto it = robots_touching_.find(key);
    int index;
    if (it == robots_touching_.end()) {
      v1::RunCollision col;
      col.set_tick(tick);
      col.set_robot(run_.robots->robots[static_cast<size_t>(c.robot)].name);
      col.set_link(pairs_->BodyName(c.robot, c.body));
      col.set_other_robot(run_.robots->robots[static_cast<size_t>(c.other)].name);
      col.set_other_link(pairs_->BodyName(c.other, c.other_body));
      col.set_step(active[static_cast<size_t>(c.robot)]);
      if (const v1::ProgramSegment* seg =
              SegmentAt(c.robot, state.robots[static_cast<size_t>(c.robot)].sample)) {
        col.set_segment(seg->kind());
        col.set_collision_checked(seg->collision_checked());
      }
      index = static_cast<int>(collisions_.size());
      collisions_.push_back(col);
    } else {
      index = it->second;
    }
    auto& col = collisions_[static_cast<size_t>(index)];
    col.set_depth_m(std::max(col.depth_m(), c.depth_m));
    now[key] = index;
  }
  robots_touching_ = std::move(now);
}

const v1::ProgramSegment* RunObserver::SegmentAt(int robot, int64_t sample) const {
  const auto& v = segment_steps_[static_cast<size_t>(robot)];
  auto it = std::upper_bound(v.begin(), v.end(), std::pair<int64_t, int>(sample, INT32_MAX));
  if (it == v.begin()) return nullptr;
  return &run_.robots->robots[static_cast<size_t>(robot)].track->segments(std::prev(it)->second);
}

int RunObserver::StepOf(int robot, int64_t sample) const {
  const v1::ProgramSegment* s = SegmentAt(robot, sample);
  return !s || s->kind() == v1::SEGMENT_KIND_WAIT ? -1 : s->step();
}

void RunObserver::Observe(const v1::Frame& frame, const scene::PhysicsScene& scene,
                          double compute_ms) {
  compute_ms_.push_back(compute_ms);
  const scene::SceneState& state = scene.state();
  const scene::SceneRobots& robots = *scene.robots();
  if (done_at_ < 0 && robots.done(state)) done_at_ = frame.tick();
  if (robots.corrections().size() != corrections_.size()) corrections_ = robots.corrections();
  const auto& model = run_.assembly;
  std::vector<int> active(run_.robots->robots.size());
  for (size_t r = 0; r < active.size(); ++r)
    active[r] = StepOf(static_cast<int>(r), state.robots[r].sample);

  // Collisions: one per episode of a (robot, link, part) contact.
  std::map<std::tuple<int, int, int>, int> now;
  for (const scene::LinkContact& c : robots.contacts()) {
    const auto key = std::make_tuple(c.robot, c.link, c.part);
    auto it = touching_.find(key);
    int index;
    if (it == touching_.end()) {
      v1::RunCollision col;
      col.set_tick(frame.tick());
      const auto& rm = run_.robots->robots[static_cast<size_t>(c.robot)];
      col.set_robot(rm.name);
      col.set_link(rm.kinematics->link_names()[static_cast<size_t>(c.link)]);
      if (c.part >= 0) col.set_part(model.instances[static_cast<size_t>(c.part)].name);
      col.set_step(active[static_cast<size_t>(c.robot)]);
      if (const v1::ProgramSegment* seg =
              SegmentAt(c.robot, state.robots[static_cast<size_t>(c.robot)].sample)) {
        col.set_segment(seg->kind());
        col.set_collision_checked(seg->collision_checked());
      }
      index = static_cast<int>(collisions_.size());
      collisions_.push_back(col);
    } else {
      index = it->second;
    }
    auto& col = collisions_[static_cast<size_t>(index)];
    col.set_depth_m(std::max(col.depth_m(), c.depth_m));
    now[key] = index;
  }
  touching_ = std::move(now);
  ObserveRobotPairs(state, robots, active, frame.tick());
  ++ticks_;

  for (size_t i = 0; i < steps_.size(); ++i) {
    StepWatch& w = steps_[i];
    const v1::PlanStepRecord& step = plan_.steps(static_cast<int>(i));
    if (w.robot < 0) continue;
    const bool is_active = active[static_cast<size_t>(w.robot)] == step.index();
    const int side = state.robots[static_cast<size_t>(w.robot)].side;
    for (const v1::Event& e : frame.events()) {
      if (e.mate() == step.mate()) {
        if (e.kind() == v1::EVENT_KIND_ASSEMBLED && w.assembled < 0) {
          w.assembled = e.tick();
          if (w.inserted < 0) w.made = w.last;
        }
        if (e.kind() == v1::EVENT_KIND_REFUSED && w.refused < 0) w.refused = e.tick();
        if (e.kind() == v1::EVENT_KIND_SCREW_PROGRESS && w.inserted < 0) {
          w.inserted = e.tick();
          w.made = w.last;
        }
      }
      if (!is_active || e.hand() != scene::ProtoSide(side)) continue;
      if (e.kind() == v1::EVENT_KIND_GRASP) w.grasped = true;
      if (e.kind() == v1::EVENT_KIND_RELEASE && w.slipped < 0 && w.assembled < 0) {
        // Released while the gripper's last order was to close: it slipped.
        const auto& rs = state.robots[static_cast<size_t>(w.robot)];
        const auto& ins = run_.robots->robots[static_cast<size_t>(w.robot)].track->instructions();
        for (int k = rs.next_instruction - 1; k >= 0; --k) {
          const auto kind = ins[k].kind();
          if (kind == v1::INSTRUCTION_KIND_GRIPPER_OPEN) break;
          if (kind == v1::INSTRUCTION_KIND_GRIPPER_CLOSE) {
            w.slipped = e.tick();
            break;
          }
        }
      }
    }
    if (!is_active || w.mate < 0 || w.assembled >= 0) continue;
    if (w.first_collision < 0)
      for (const auto& [key, index] : touching_)
        if (std::get<0>(key) == w.robot && std::get<2>(key) >= 0) w.first_collision = index;
    if (w.first_collision < 0)
      for (const auto& [key, index] : robots_touching_)
        if (std::get<0>(key) == w.robot || std::get<2>(key) == w.robot) w.first_collision = index;
    const scene::MateModel& m = model.mates[static_cast<size_t>(w.mate)];
    Eigen::Isometry3d desired = m.T_a_b;
    if (m.threaded && w.inserted < 0)
      desired = desired * Eigen::Translation3d(0, m.thread_length_m, 0);
    const Eigen::Isometry3d T_world_a = scene::PartPose(state, m.part_a);
    const Eigen::Isometry3d T_world_b = scene::PartPose(state, m.part_b);
    const assembly::MateCheck c = assembly::CheckMate(T_world_a, T_world_b, desired, m.thresholds);
    // The miss that counts is while the gripper holds a part of the mate
    // (the mate can only be made then, scene_mates); after the release a
    // part lying on another is no attempt.
    const auto held = [&](int part) {
      return state.bodies[static_cast<size_t>(state.parts[static_cast<size_t>(part)].body)]
          .grasp[static_cast<size_t>(side)]
          .grasped();
    };
    if (!held(m.part_a) && !held(m.part_b)) continue;
    w.last.distance_m = c.distance_m;
    w.last.beta_deg = c.beta_deg;
    w.last.gamma_deg = c.gamma_deg;
    w.last.offset_m = (T_world_a.inverse() * T_world_b).translation() - desired.translation();
    w.last.tick = frame.tick();
    if (c.distance_m < w.best.distance_m) w.best = w.last;
  }
}

std::string RunObserver::Correction(int step) const {
  for (const scene::InsertionCorrection& c : corrections_) {
    if (c.step != step) continue;
    const std::string& a = run_.assembly.instances[static_cast<size_t>(c.part_a)].name;
    const std::string measured = a + " " + Mm(c.mating_m) + " / " + Deg(c.mating_deg) +
                                 " from the compile's, the part in the gripper " + Mm(c.grip_m) +
                                 " / " + Deg(c.grip_deg) + " from its grip";
    if (!c.applied) return "; insertion not corrected: " + c.why_not;
    return "; insertion corrected by " + Mm(c.tcp_m) + " / " + Deg(c.tcp_deg) + " (" + measured +
           ")";
  }
  return "";
}

v1::RobotRunReport RunObserver::Report() const {
  v1::RobotRunReport out;
  bool all = collisions_.empty();
  for (size_t i = 0; i < steps_.size(); ++i) {
    const StepWatch& w = steps_[i];
    const v1::PlanStepRecord& step = plan_.steps(static_cast<int>(i));
    v1::RunStepReport* s = out.add_steps();
    s->set_step(step.index());
    s->set_mate(step.mate());
    s->set_part(step.moving_part());
    if (w.robot >= 0) s->set_robot(run_.robots->robots[static_cast<size_t>(w.robot)].name);
    s->set_tick(-1);
    const StepWatch::Miss& miss = w.assembled >= 0 ? w.made : w.best;
    if (miss.tick >= 0) {
      s->set_miss_distance_m(miss.distance_m);
      s->set_miss_beta_deg(miss.beta_deg);
      s->set_miss_gamma_deg(miss.gamma_deg);
      core::ToProto(miss.offset_m, s->mutable_miss_offset_m());
    }
    const std::string by =
        Mm(miss.distance_m) + " / " + Deg(miss.beta_deg) + " (y), " + Deg(miss.gamma_deg) + " (z)";
    std::string missed = miss.tick < 0 ? "never held a part of " + step.mate()
                                       : "missed " + step.mate() + " by " + by + " at tick " +
                                             std::to_string(miss.tick);
    const std::string corrected = Correction(step.index());
    if (w.assembled >= 0) {
      s->set_outcome(v1::RUN_STEP_OUTCOME_ASSEMBLED);
      s->set_tick(w.assembled);
      s->set_detail("ASSEMBLED at tick " + std::to_string(w.assembled) +
                    (miss.tick < 0 ? "" : ", " + by + " off its CAD pose the tick before") +
                    corrected);
      continue;
    }
    missed += corrected;
    all = false;
    if (w.robot < 0) {
      s->set_outcome(v1::RUN_STEP_OUTCOME_MISSED);
      s->set_detail("no robot executes step " + std::to_string(step.index()));
    } else if (w.refused >= 0) {
      s->set_outcome(v1::RUN_STEP_OUTCOME_REFUSED);
      s->set_tick(w.refused);
      s->set_detail("refused by the assembly order at tick " + std::to_string(w.refused));
    } else if (w.slipped >= 0) {
      s->set_outcome(v1::RUN_STEP_OUTCOME_SLIPPED);
      s->set_tick(w.slipped);
      s->set_detail(step.moving_part() + " slipped from the gripper at tick " +
                    std::to_string(w.slipped) + "; " + missed);
    } else if (!w.grasped) {
      s->set_outcome(v1::RUN_STEP_OUTCOME_NOT_GRASPED);
      s->set_detail("the gripper closed without grasping " + step.moving_part() + "; " + missed);
    } else if (w.first_collision >= 0) {
      const auto& c = collisions_[static_cast<size_t>(w.first_collision)];
      s->set_outcome(v1::RUN_STEP_OUTCOME_COLLIDED);
      s->set_tick(c.tick());
      const std::string what = c.other_robot().empty()
                                   ? "link " + c.link() + " hit part " + c.part()
                                   : "robot " + c.robot() + " link " + c.link() + " hit robot " +
                                         c.other_robot() + " link " + c.other_link();
      s->set_detail(what + " at tick " + std::to_string(c.tick()) + "; " + missed);
    } else {
      s->set_outcome(v1::RUN_STEP_OUTCOME_MISSED);
      s->set_tick(miss.tick);
      s->set_detail(missed);
    }
  }
  for (const auto& c : collisions_) *out.add_collisions() = c;
  out.set_all_assembled(all && !steps_.empty());
  out.set_ticks(ticks_);
  if (pairs_) out.set_robot_contact_cycles(pairs_->cycles_checked());
  std::vector<double> sorted = compute_ms_;
  std::sort(sorted.begin(), sorted.end());
  if (!sorted.empty()) {
    out.set_tick_p99_ms(sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)]);
    out.set_tick_max_ms(sorted.back());
  }
  return out;
}

RunAssemblyModel::RunAssemblyModel(const core::AssemblyModel& source, std::unique_ptr<RunModel> run,
                                   v1::AssemblyPlan plan)
    : run_(std::move(run)), plan_(std::move(plan)) {
  name = source.name;
  description = source.description;
  proto = source.proto;
  observer_ = std::make_unique<RunObserver>(*run_, plan_);
}

std::unique_ptr<core::SceneSimulator> RunAssemblyModel::NewScene(
    const core::SceneOverrides&) const {
  return std::make_unique<RunScene>(*run_, observer_.get());
}

RunScene::RunScene(const RunModel& run, RunObserver* observer)
    : scene_(run.assembly, *run.robots, run.options), observer_(observer) {}

void RunScene::Step(const core::TickHands& hands, v1::Frame* frame) {
  const auto t0 = std::chrono::steady_clock::now();
  scene_.Step(hands, frame);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  observer_->Observe(*frame, scene_, ms);
}

}  // namespace democap::rpc
