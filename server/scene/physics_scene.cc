#include "server/scene/physics_scene.h"

#include "server/common/clock.h"
#include "server/core/transforms.h"
#include "server/scene/scene_contacts.h"
#include "server/scene/scene_grasps.h"
#include "server/scene/scene_guidance.h"
#include "server/scene/scene_hand_mapping.h"
#include "server/scene/scene_hands.h"
#include "server/scene/scene_mates.h"
#include "server/scene/scene_robots.h"
#include "server/scene/scene_screws.h"

namespace democap::scene {
namespace {

// The frame's view of the state after the tick: every part's pose, holder,
// collider level and body, and each hand's fingers with the parts they touch.
void WriteFrame(const PhysicsAssemblyModel& model, const SceneState& state,
                const PartContacts& contacts, democap::v1::Frame* frame) {
  for (size_t i = 0; i < state.parts.size(); ++i) {
    const BodyState& b = state.bodies[state.parts[i].body];
    auto* ps = frame->add_parts();
    ps->set_instance(model.instances[i].name);
    *ps->mutable_pose() = core::ToProtoPose(PartPose(state, static_cast<int>(i)));
    ps->set_grasped_by(Holder(state, static_cast<int>(i)));
    ps->set_collider(b.grasped() ? democap::v1::COLLIDER_LEVEL_FAST
                                 : democap::v1::COLLIDER_LEVEL_ACCURATE);
    ps->set_body(model.instances[b.parts[0]].name);
  }
  for (auto& hs : *frame->mutable_hands()) {
    const int side = hs.hand().side() == democap::v1::HAND_SIDE_LEFT ? 0 : 1;
    for (int f = 0; f < 6; ++f) {
      democap::v1::FingerContact* fc = nullptr;
      for (size_t i = 0; i < state.parts.size(); ++i) {
        if (!contacts[i][side].touching[f]) continue;
        if (!fc) {
          fc = hs.add_contacts();
          fc->set_finger(static_cast<democap::v1::Finger>(f));
        }
        fc->add_parts(model.instances[i].name);
      }
    }
  }
}

}  // namespace

PhysicsScene::PhysicsScene(const PhysicsAssemblyModel& model, PhysicsOptions options)
    : PhysicsScene(model, InitialState(model), options) {}

PhysicsScene::PhysicsScene(const PhysicsAssemblyModel& model, SceneState state,
                           PhysicsOptions options)
    : model_(model),
      options_(options),
      state_(std::move(state)),
      world_(model_, options_, &state_) {
  DEMOCAP_CHECK(state_.parts.size() == model_.instances.size() &&
                state_.mate_was_satisfied.size() == model_.mates.size())
      << "a state of another model: " << state_.parts.size() << " parts, "
      << model_.instances.size() << " instances";
}

namespace {

SceneState WithRobots(const PhysicsAssemblyModel& model, const RobotSceneModel& robots) {
  SceneState s = InitialState(model);
  s.robots = InitialRobotStates(robots);
  return s;
}

}  // namespace

PhysicsScene::PhysicsScene(const PhysicsAssemblyModel& model, const RobotSceneModel& robots,
                           PhysicsOptions options)
    : PhysicsScene(model, WithRobots(model, robots), options) {
  DEMOCAP_CHECK(options_.substeps == robots.cycles_per_tick)
      << "a robot run steps once per control cycle: substeps " << options_.substeps << ", "
      << robots.cycles_per_tick << " cycles per tick";
  robots_ = std::make_unique<SceneRobots>(model_, robots, &world_, &state_);
}

PhysicsScene::~PhysicsScene() = default;

void PhysicsScene::Step(const core::TickHands& tracked, democap::v1::Frame* frame) {
  core::TickHands mapped;
  if (state_.hand_mapping) {
    mapped = tracked;
    MapHands(model_, &state_, &mapped, frame);
  }
  PoseHands(model_.environment.hand, state_.hand_mapping ? mapped : tracked, &state_);
  if (robots_) robots_->BeginTick(&state_);
  AdvanceGraspTargets(&state_);
  for (int k = 0; k < options_.substeps; ++k) {
    if (robots_) robots_->PoseLinks(k);
    ServoGrasped(static_cast<double>(k + 1) / options_.substeps, options_.substeps, &state_,
                 &world_);
    world_.Step(kTickS / options_.substeps, &state_);
    if (robots_) robots_->CollectContacts(state_);
  }
  const PartContacts contacts = QueryContacts(model_, options_, state_);
  UpdateGrasps(contacts, model_, &state_, &world_, frame);
  DriveScrews(model_, options_, &state_, &world_, frame);
  CheckMates(model_, options_, &state_, &world_, frame);
  Guidance(model_, &state_, frame);
  WriteFrame(model_, state_, contacts, frame);
  if (robots_) robots_->WriteFrame(state_, frame);
  frame->set_state_hash(state_.Hash());
}

void PhysicsScene::SetHandMapping(const democap::v1::HandMapping& resolved) {
  if (!state_.hand_mapping) state_.hand_mapping.emplace();
  core::SetOptions(resolved, &*state_.hand_mapping);
}

int PhysicsScene::PartIndex(const std::string& instance) const {
  for (size_t i = 0; i < model_.instances.size(); ++i)
    if (model_.instances[i].name == instance) return static_cast<int>(i);
  return -1;
}

std::optional<double> PhysicsScene::ScrewAdvance(const std::string& mate) const {
  for (const ScrewState& s : state_.screws)
    if (model_.mates[s.mate].spec.name() == mate) return s.joint.advance_m();
  return std::nullopt;
}

void PhysicsScene::StepWorldOnly() {
  for (int k = 0; k < options_.substeps; ++k) world_.Step(kTickS / options_.substeps, &state_);
}

std::unique_ptr<core::SceneSimulator> PhysicsAssemblyModel::NewScene(
    const core::SceneOverrides& overrides) const {
  PhysicsOptions options;
  options.overrides = overrides;
  return std::make_unique<PhysicsScene>(*this, options);
}

}  // namespace democap::scene
