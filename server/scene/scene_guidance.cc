#include "server/scene/scene_guidance.h"

#include <algorithm>
#include <string>

#include "server/assembly/guidance.h"
#include "server/core/transforms.h"
#include "server/scene/scene_events.h"

namespace democap::scene {

void Guidance(const PhysicsAssemblyModel& model, SceneState* state, democap::v1::Frame* frame) {
  const auto name = [&](int part) -> const std::string& { return model.instances[part].name; };
  const auto spec = [&](int part) -> const democap::v1::PartClassSpec& {
    return model.classes[model.instances[part].part_class].spec;
  };
  std::vector<int> held;
  for (size_t bi = 0; bi < state->bodies.size(); ++bi) {
    BodyState& b = state->bodies[bi];
    if (!b.alive()) continue;
    std::string targets;
    if (b.grasped() && state->order) {
      const assembly::OrderState& order = *state->order;
      for (const MateModel& m : model.mates) {
        if (order.mates_done().count(m.spec.name())) continue;
        const bool a_in = state->parts[m.part_a].body == static_cast<int>(bi);
        const bool b_in = state->parts[m.part_b].body == static_cast<int>(bi);
        if (a_in == b_in) continue;
        const int mine = a_in ? m.part_a : m.part_b, other = a_in ? m.part_b : m.part_a;
        if (!model.graph->CanJoin(*order.SubAssemblyOf(name(mine)),
                                  *order.SubAssemblyOf(name(other)), order.mates_done()))
          continue;
        auto* arrow = frame->add_arrows();
        arrow->set_from_instance(name(mine));
        arrow->set_to_instance(name(other));
        const auto centre = [&](int p) {
          return Eigen::Vector3d(PartPose(*state, p) *
                                 core::ToEigen(spec(p).assembly_centre().position_m()));
        };
        core::ToProto(centre(mine), arrow->mutable_tail_m());
        core::ToProto(centre(other), arrow->mutable_head_m());
        *arrow->mutable_color() = assembly::ArrowColor(spec(mine).color());
        targets += (targets.empty() ? "" : ", ") + name(other);
      }
    }
    if (!targets.empty() && targets != b.last_guidance)
      AddEvent(frame, democap::v1::EVENT_KIND_GUIDANCE, name(b.parts[0]), "arrows to " + targets);
    b.last_guidance = targets;
    if (b.grasped()) held.push_back(static_cast<int>(bi));
  }
  std::string cue;
  for (size_t i = 0; i < held.size() && cue.empty(); ++i)
    for (size_t j = i + 1; j < held.size() && cue.empty(); ++j)
      for (int pa : state->bodies[held[i]].parts)
        for (int pb : state->bodies[held[j]].parts) {
          auto it = model.tutorials.find(std::minmax(name(pa), name(pb)));
          if (it == model.tutorials.end() || !cue.empty()) continue;
          auto* t = frame->mutable_tutorial();
          t->set_part_a(it->first.first);
          t->set_part_b(it->first.second);
          t->set_media(it->second);
          cue = it->second;
        }
  if (!cue.empty() && cue != state->last_tutorial)
    AddEvent(frame, democap::v1::EVENT_KIND_TUTORIAL, frame->tutorial().part_a(), "tutorial " + cue)
        ->set_other_part(frame->tutorial().part_b());
  state->last_tutorial = cue;
}

}  // namespace democap::scene
