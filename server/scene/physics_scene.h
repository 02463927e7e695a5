// A session's physical scene (capture framework §II-A..F): the assembly's
// parts as rigid bodies on a table, the tracked hands as bones. One tick is
// a list of stages, each in a file named for it, over one SceneState
// (scene_state.h) that a SceneWorld (the Bullet engine) advances:
//
//   scene_hand_mapping  tracked hands to virtual hands (position/velocity
//                       control, workcell paper §4), with a hand mapping
//   scene_hands     the hand samples as collision geometry
//   scene_grasps    grasped bodies' servo targets, then (after the contacts)
//                   the 5-frame grasp hysteresis
//   scene_world     Bullet substeps: table, bodies, merging, fixing
//   scene_contacts  per-finger contacts of the hands with the parts
//   scene_screws    inserted bolts turned and advanced
//   scene_mates     mate conditions, snapping and merging, bolt insertion
//   scene_guidance  guidance arrows and tutorial cues
//   scene_robots    a robot run's robots: controller, fingers, links
//                   (before the substeps, at each, and into the frame)
//
// See docs/physics.md.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "server/core/scene_simulator.h"
#include "server/scene/assembly_model.h"
#include "server/scene/physics_options.h"
#include "server/scene/scene_state.h"
#include "server/scene/scene_world.h"

namespace democap::scene {

struct RobotSceneModel;
class SceneRobots;

class PhysicsScene final : public core::SceneSimulator {
 public:
  // A scene at the model's initial state. `model` must outlive the scene
  // (the session holds both).
  explicit PhysicsScene(const PhysicsAssemblyModel& model, PhysicsOptions options = {});
  // A scene that continues from `state`, taken from a scene of the same
  // model (scene_state.h says what a rebuilt world does not carry over).
  PhysicsScene(const PhysicsAssemblyModel& model, SceneState state, PhysicsOptions options = {});
  // A robot run's scene (scene_robots.h): the model's initial state with
  // the robots at their programs' first samples. `robots` must outlive the
  // scene; options.substeps must be robots.cycles_per_tick (checked).
  PhysicsScene(const PhysicsAssemblyModel& model, const RobotSceneModel& robots,
               PhysicsOptions options);
  ~PhysicsScene() override;
  PhysicsScene(const PhysicsScene&) = delete;
  PhysicsScene& operator=(const PhysicsScene&) = delete;

  void Step(const core::TickHands& hands, democap::v1::Frame* frame) override;
  void SetHandMapping(const democap::v1::HandMapping& resolved) override;

  const SceneState& state() const { return state_; }

  // For tests and benchmarks.
  int part_count() const { return static_cast<int>(state_.parts.size()); }
  int PartIndex(const std::string& instance) const;  // -1 if unknown
  Eigen::Isometry3d PartPose(int part) const { return scene::PartPose(state_, part); }
  democap::v1::GraspHolder Holder(int part) const { return scene::Holder(state_, part); }
  int BodyOf(int part) const {
    return state_.parts[part].body;
  }  // parts in one rigid body share it
  const assembly::OrderState* order() const { return state_.order ? &*state_.order : nullptr; }
  // Screw advance of a threaded mate being driven, if any (metres).
  std::optional<double> ScrewAdvance(const std::string& mate) const;
  // The bare Bullet step of this world (what Step() spends in Bullet).
  void StepWorldOnly();
  // The robot stage of a robot run's scene; null otherwise.
  const SceneRobots* robots() const { return robots_.get(); }

 private:
  const PhysicsAssemblyModel& model_;
  const PhysicsOptions options_;
  SceneState state_;
  SceneWorld world_;
  std::unique_ptr<SceneRobots> robots_;  // after world_: its bodies leave the world first
};

}  // namespace democap::scene
