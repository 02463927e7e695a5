#include "server/scene/scene_mates.h"

#include <algorithm>

#include "server/assembly/mate_condition.h"
#include "server/scene/scene_events.h"

namespace democap::scene {
namespace {

double Threshold(double file_value, double override_value) {
  return override_value > 0 ? override_value : file_value;
}

}  // namespace

// §II-B: each mate's conditions are evaluated every tick, in any order; a
// mate is made when all hold while one of its parts is held, if the order
// graph allows the join (§II-C); otherwise the attempt is REFUSED, once per
// approach.
void CheckMates(const PhysicsAssemblyModel& model, const PhysicsOptions& options, SceneState* state,
                SceneWorld* world, democap::v1::Frame* frame) {
  if (!state->order) return;
  assembly::OrderState& order = *state->order;
  for (size_t mi = 0; mi < model.mates.size(); ++mi) {
    const MateModel& m = model.mates[mi];
    const std::string& name = m.spec.name();
    if (order.mates_done().count(name)) continue;
    if (std::any_of(state->screws.begin(), state->screws.end(),
                    [&](const ScrewState& s) { return s.mate == static_cast<int>(mi); }))
      continue;
    const int a_body = state->parts[m.part_a].body, b_body = state->parts[m.part_b].body;
    if (a_body == b_body ||
        (!state->bodies[a_body].grasped() && !state->bodies[b_body].grasped())) {
      state->mate_was_satisfied[mi] = false;
      continue;
    }
    assembly::MateThresholds t = m.thresholds;
    t.theta1_deg = Threshold(t.theta1_deg, options.overrides.theta1_deg);
    t.theta2_deg = Threshold(t.theta2_deg, options.overrides.theta2_deg);
    t.radius_m = Threshold(t.radius_m, options.overrides.radius_m);
    // A threaded mate is checked at the entry pose: the bolt backed out by the thread length.
    Eigen::Isometry3d desired = m.T_a_b;
    if (m.threaded) desired = desired * Eigen::Translation3d(0, m.thread_length_m, 0);
    const assembly::MateCheck check =
        assembly::CheckMate(PartPose(*state, m.part_a), PartPose(*state, m.part_b), desired, t);
    const bool now = check.all();
    const bool entered = now && !state->mate_was_satisfied[mi];
    state->mate_was_satisfied[mi] = now;
    if (!now) continue;
    DEMOCAP_CHECK(order.SubAssemblyOf(m.spec.part_a()) && order.SubAssemblyOf(m.spec.part_b()))
        << "mate " << name << ": a part the order graph does not know";
    if (!model.graph->CanJoin(*order.SubAssemblyOf(m.spec.part_a()),
                              *order.SubAssemblyOf(m.spec.part_b()), order.mates_done())) {
      if (entered) {
        auto* e = AddEvent(frame, democap::v1::EVENT_KIND_REFUSED, m.spec.part_b(),
                           "mate " + name + " is not allowed yet by the assembly order");
        e->set_other_part(m.spec.part_a());
        e->set_mate(name);
      }
      continue;
    }
    if (m.threaded) {
      auto joint = assembly::ScrewJoint::Make(m.pitch_m, m.thread_length_m);
      if (!joint.ok()) {  // validated at load
        if (entered)
          RecordError(frame, m.spec.part_b(), name,
                      "mate " + name + ": " + joint.status().message());
        continue;
      }
      SetFixed(a_body, true, state, world);
      state->bodies[b_body].constrained = true;
      SetFixed(b_body, true, state, world);
      SetPartPose(m.part_b, PartPose(*state, m.part_a) * desired, state, world);
      state->screws.push_back(ScrewState{static_cast<int>(mi), *joint, 0, std::nullopt, false});
      auto* e = AddEvent(frame, democap::v1::EVENT_KIND_SCREW_PROGRESS, m.spec.part_b(),
                         m.spec.part_b() + " inserted into " + m.spec.part_a());
      e->set_other_part(m.spec.part_a());
      e->set_mate(name);
      e->set_value(0);
      continue;
    }
    // The join first: refused, nothing of the mate is applied. Then B (and
    // its body) snaps to the exact mated pose and the bodies merge.
    std::vector<std::string> made;
    if (Status joined = Join(options, name, *model.graph, &order, &made); !joined.ok()) {
      if (entered)
        RecordError(frame, m.spec.part_b(), name, "mate " + name + ": " + joined.message());
      continue;
    }
    SetPartPose(m.part_b, PartPose(*state, m.part_a) * m.T_a_b, state, world);
    MergeJoined(model, m, a_body, b_body, made, "onto", state, world, frame);
  }
}

void MergeJoined(const PhysicsAssemblyModel& model, const MateModel& m, int a_body, int b_body,
                 const std::vector<std::string>& made, const char* preposition, SceneState* state,
                 SceneWorld* world, democap::v1::Frame* frame) {
  std::vector<int> members = state->bodies[a_body].parts;
  members.insert(members.end(), state->bodies[b_body].parts.begin(),
                 state->bodies[b_body].parts.end());
  BuildBody(model, members, {a_body, b_body}, state, world);
  for (const auto& made_mate : made) {
    auto* e = AddEvent(frame, democap::v1::EVENT_KIND_ASSEMBLED, m.spec.part_b(),
                       m.spec.part_b() + " assembled " + preposition + " " + m.spec.part_a());
    e->set_other_part(m.spec.part_a());
    e->set_mate(made_mate);
  }
}

}  // namespace democap::scene
