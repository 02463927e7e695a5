#include "server/scene/scene_grasps.h"

#include <string>

#include "server/common/clock.h"
#include "server/scene/scene_events.h"
#include "server/scene/scene_robots.h"

namespace democap::scene {
namespace {

// How much faster than its goal the servo may move a grasped body to catch
// up with it: 1 mm and 1.1 degrees per 10 ms substep (ServoGrasped).
constexpr double kServoCatchUpM_S = 0.1;
constexpr double kServoCatchUpRad_S = 2.0;

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double f) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = a.translation() + f * (b.translation() - a.translation());
  out.linear() = Eigen::Quaterniond(a.rotation())
                     .slerp(f, Eigen::Quaterniond(b.rotation()))
                     .toRotationMatrix();
  return out;
}

}  // namespace

void AdvanceGraspTargets(SceneState* state) {
  for (BodyState& b : state->bodies) {
    if (!b.alive() || b.driver < 0) continue;
    b.target_prev = b.target;
    if (state->hands[b.driver]) b.target = state->hands[b.driver]->T_world_palm * b.T_palm_body;
  }
}

void ServoGrasped(double fraction, int substeps, SceneState* state, SceneWorld* world) {
  const double h = kTickS / substeps;
  for (size_t bi = 0; bi < state->bodies.size(); ++bi) {
    const BodyState& b = state->bodies[bi];
    if (!b.alive() || b.driver < 0 || b.fixed || b.constrained) continue;
    const Eigen::Isometry3d goal = Interpolate(b.target_prev, b.target, fraction);
    const Eigen::Isometry3d& now = b.T_world_body;
    Eigen::Vector3d v = (goal.translation() - now.translation()) / h;
    const Eigen::AngleAxisd err(
        Eigen::Quaterniond(goal.rotation() * now.rotation().transpose()).normalized());
    Eigen::Vector3d w = err.axis() * (err.angle() / h);
    // No faster than the goal itself moves plus a catch-up speed: a body
    // blocked by another is pressed into it at about the hand's speed, not at
    // its growing error / 10 ms, which drove the sparse 200-sphere shells
    // through each other (8.7 mm into a heavy block pushed at 0.05 m/s).
    // A free body is on its goal every substep, so it still tracks exactly.
    const double goal_speed =
        (b.target.translation() - b.target_prev.translation()).norm() / kTickS;
    const double goal_turn =
        Eigen::AngleAxisd(b.target.rotation() * b.target_prev.rotation().transpose()).angle() /
        kTickS;
    const double v_max = goal_speed + kServoCatchUpM_S;
    const double w_max = goal_turn + kServoCatchUpRad_S;
    if (v.norm() > v_max) v *= v_max / v.norm();
    if (w.norm() > w_max) w *= w_max / w.norm();
    world->SetVelocity(static_cast<int>(bi), v, w, state);
  }
}

void UpdateGrasps(const PartContacts& contacts, const PhysicsAssemblyModel& model,
                  SceneState* state, SceneWorld* world, democap::v1::Frame* frame) {
  for (size_t bi = 0; bi < state->bodies.size(); ++bi) {
    BodyState& b = state->bodies[bi];
    const int body = static_cast<int>(bi);
    if (!b.alive()) continue;
    for (int side = 0; side < 2; ++side) {
      HandPartContacts c;
      for (int p : b.parts)
        for (int f = 0; f < 6; ++f)
          if (contacts[p][side].touching[f]) {
            c.touching[f] = true;
            c.normal[f] += contacts[p][side].normal[f];
          }
      // A robot run's closed gripper keeps its hold across a threaded snap of
      // the part it holds until the arm has finished the insertion
      // (scene_robots.h HoldsAcrossSnap); false in a capture.
      const bool computed =
          state->hands[side] && (ComputedAsGrasping(c) || HoldsAcrossSnap(*state, side, body));
      if (!b.grasp[side].Update(computed)) continue;
      const std::string& root = model.instances[b.parts[0]].name;
      if (b.grasp[side].grasped()) {
        AddEvent(frame, democap::v1::EVENT_KIND_GRASP, root,
                 std::string(SideName(side)) + " hand grasps " + root)
            ->set_hand(ProtoSide(side));
        if (b.driver < 0) {
          b.driver = side;
          b.T_palm_body = state->hands[side]->T_world_palm.inverse() * b.T_world_body;
          b.target = b.target_prev = b.T_world_body;
          world->SetGravity(body, false, state);
        }
      } else {
        AddEvent(frame, democap::v1::EVENT_KIND_RELEASE, root,
                 std::string(SideName(side)) + " hand releases " + root)
            ->set_hand(ProtoSide(side));
        if (b.driver == side) {
          const int other = 1 - side;
          if (b.grasp[other].grasped() && state->hands[other]) {
            b.driver = other;
            b.T_palm_body = state->hands[other]->T_world_palm.inverse() * b.T_world_body;
            b.target = b.target_prev = b.T_world_body;
          } else {
            b.driver = -1;
            if (b.fixed)
              world->Wake(body, state);
            else
              world->SetGravity(body, true, state);
          }
        }
      }
    }
  }
}

}  // namespace democap::scene
