#include "server/scene/scene_screws.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "server/core/transforms.h"
#include "server/scene/scene_events.h"
#include "server/scene/scene_mates.h"
#include "server/scene/scene_robots.h"

namespace democap::scene {
namespace {

// What turns the bolt of `m`: a grasped screwdriver whose tip engages its
// head (sets *ratchet from the tool), else the palm of the hand driving the
// bolt's body; nullopt when nothing does.
std::optional<Eigen::Quaterniond> Driver(const PhysicsAssemblyModel& model,
                                         const PhysicsOptions& options, const SceneState& state,
                                         const MateModel& m, bool* ratchet) {
  const Eigen::Isometry3d T_world_bolt = PartPose(state, m.part_b);
  const Eigen::Vector3d axis = T_world_bolt.rotation().col(1);
  const Eigen::Vector3d head = T_world_bolt * m.drive_m;
  for (size_t pi = 0; pi < state.parts.size(); ++pi) {
    const PartClassModel& cls = model.classes[model.instances[pi].part_class];
    if (!cls.spec.tool() || !state.bodies[state.parts[pi].body].grasped()) continue;
    const Eigen::Isometry3d T_tool = PartPose(state, static_cast<int>(pi));
    const Eigen::Vector3d tip = T_tool * core::ToEigen(cls.spec.tool_tip().position_m());
    const double angle =
        std::acos(std::clamp(std::abs(T_tool.rotation().col(1).dot(axis)), 0.0, 1.0));
    if ((tip - head).norm() <= options.engage_distance_m &&
        angle <= options.engage_angle_deg * M_PI / 180) {
      *ratchet = cls.spec.ratchet();
      return Eigen::Quaterniond(T_tool.rotation());
    }
  }
  const BodyState& bolt_body = state.bodies[state.parts[m.part_b].body];
  if (bolt_body.driver >= 0 && state.hands[bolt_body.driver]) {
    const Eigen::Quaterniond palm(state.hands[bolt_body.driver]->T_world_palm.rotation());
    // A robot run's gripper: its spindle's turning adds to its palm's.
    if (auto spindle = SpindleTurn(state, bolt_body.driver, -axis)) return *spindle * palm;
    return palm;
  }
  return std::nullopt;
}

}  // namespace

void DriveScrews(const PhysicsAssemblyModel& model, const PhysicsOptions& options,
                 SceneState* state, SceneWorld* world, democap::v1::Frame* frame) {
  for (auto it = state->screws.begin(); it != state->screws.end();) {
    ScrewState& s = *it;
    const MateModel& m = model.mates[s.mate];
    const Eigen::Isometry3d T_world_a = PartPose(*state, m.part_a);
    // The bolt's class y points from its tip to its head; it advances along
    // −y. Right-hand thread: turning positively about the direction of
    // advance (clockwise seen from the head) screws it in.
    const Eigen::Vector3d advance_dir = -PartPose(*state, m.part_b).rotation().col(1);
    bool ratchet = false;
    const std::optional<Eigen::Quaterniond> driver = Driver(model, options, *state, m, &ratchet);
    double turn = 0;
    if (driver && s.driver_prev)
      turn = assembly::TwistAboutAxisDeg(*s.driver_prev, *driver, advance_dir);
    if (ratchet && turn < 0) turn = 0;  // turned back, a ratchet slips
    s.driver_prev = driver;
    if (turn != 0) {
      s.joint.Rotate(turn);
      const double theta = s.joint.turns() * 360;
      const Eigen::Isometry3d entry =
          m.T_a_b * Eigen::Translation3d(0, m.thread_length_m - s.joint.advance_m(), 0) *
          Eigen::AngleAxisd(-theta * M_PI / 180, Eigen::Vector3d::UnitY());
      SetPartPose(m.part_b, T_world_a * entry, state, world);
      if (std::abs(theta - s.reported_deg) >= 90 || s.joint.done()) {
        s.reported_deg = theta;
        auto* e = AddEvent(frame, democap::v1::EVENT_KIND_SCREW_PROGRESS, m.spec.part_b(),
                           "advance " + std::to_string(s.joint.advance_m() * 1000) + " mm");
        e->set_other_part(m.spec.part_a());
        e->set_mate(m.spec.name());
        e->set_value(s.joint.advance_m());
      }
    }
    if (!s.joint.done()) {
      ++it;
      continue;
    }
    // Done: the join first (refused, the bolt stays inserted and seated and
    // the join is tried again next tick); then the bolt at its CAD pose
    // (turned by whole turns only), one body with its target, target freed.
    std::vector<std::string> made;
    if (Status joined = Join(options, m.spec.name(), *model.graph, &*state->order, &made);
        !joined.ok()) {
      if (!s.join_refused)
        RecordError(frame, m.spec.part_b(), m.spec.name(),
                    "mate " + m.spec.name() + ": " + joined.message());
      s.join_refused = true;
      ++it;
      continue;
    }
    SetPartPose(m.part_b,
                T_world_a * m.T_a_b *
                    Eigen::AngleAxisd(-s.joint.turns() * 2 * M_PI, Eigen::Vector3d::UnitY()),
                state, world);
    auto* done = AddEvent(frame, democap::v1::EVENT_KIND_SCREW_DONE, m.spec.part_b(),
                          m.spec.part_b() + " screwed home into " + m.spec.part_a());
    done->set_other_part(m.spec.part_a());
    done->set_mate(m.spec.name());
    done->set_value(s.joint.advance_m());
    const int a_body = state->parts[m.part_a].body, b_body = state->parts[m.part_b].body;
    it = state->screws.erase(it);
    SetFixed(a_body, false, state, world);
    state->bodies[b_body].constrained = false;
    SetFixed(b_body, false, state, world);
    MergeJoined(model, m, a_body, b_body, made, "into", state, world, frame);
  }
}

}  // namespace democap::scene
