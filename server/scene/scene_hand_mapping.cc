#include "server/scene/scene_hand_mapping.h"

#include <limits>

#include "server/core/hand_mapping.h"
#include "server/core/transforms.h"

namespace democap::scene {
namespace {

Eigen::Vector3d Centre(const PhysicsAssemblyModel& model, const SceneState& state, int part) {
  const auto& spec = model.classes[model.instances[part].part_class].spec;
  return PartPose(state, part) * core::ToEigen(spec.assembly_centre().position_m());
}

}  // namespace

std::optional<double> TargetDistance(const PhysicsAssemblyModel& model, const SceneState& state,
                                     int side) {
  double best = std::numeric_limits<double>::infinity();
  int held = -1;
  for (size_t bi = 0; bi < state.bodies.size(); ++bi)
    if (state.bodies[bi].alive() && state.bodies[bi].grasp[side].grasped())
      held = static_cast<int>(bi);
  if (held >= 0) {
    // No mate left to make with what it holds (the work just done): the
    // rule does not apply, the hand keeps its mode (a release stays in it).
    if (!state.order) return std::nullopt;
    const assembly::OrderState& order = *state.order;
    bool any = false;
    const auto name = [&](int p) -> const std::string& { return model.instances[p].name; };
    for (const MateModel& m : model.mates) {
      if (order.mates_done().count(m.spec.name())) continue;
      const bool a_in = state.parts[m.part_a].body == held;
      const bool b_in = state.parts[m.part_b].body == held;
      if (a_in == b_in) continue;
      const int mine = a_in ? m.part_a : m.part_b, other = a_in ? m.part_b : m.part_a;
      if (!model.graph->CanJoin(*order.SubAssemblyOf(name(mine)), *order.SubAssemblyOf(name(other)),
                                order.mates_done()))
        continue;
      best = std::min(best, (Centre(model, state, mine) - Centre(model, state, other)).norm());
      any = true;
    }
    if (!any) return std::nullopt;
    return best;
  }
  if (!state.hands[side]) return std::nullopt;
  const Eigen::Vector3d palm = state.hands[side]->T_world_palm.translation();
  for (size_t p = 0; p < state.parts.size(); ++p) {
    if (state.bodies[state.parts[p].body].grasped()) continue;
    best = std::min(best, (Centre(model, state, static_cast<int>(p)) - palm).norm());
  }
  return best;
}

void MapHands(const PhysicsAssemblyModel& model, SceneState* state, core::TickHands* hands,
              democap::v1::Frame* frame) {
  if (!state->hand_mapping) return;
  const SceneState& s = *state;
  core::MapHands([&](int side) { return TargetDistance(model, s, side); }, &*state->hand_mapping,
                 hands, frame);
}

}  // namespace democap::scene
