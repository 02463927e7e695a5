// A robot run's scene and what watches it (robot_run.cc): the assembly on
// the workcell's table with the robot stage, and the observer that turns
// the frames and the stage's link contacts into the RobotRunReport.
// Internal to server/rpc.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <set>
#include <tuple>
#include <vector>

#include "democap/v1/plan.pb.h"
#include "democap/v1/robot_program.pb.h"
#include "server/core/scene_simulator.h"
#include "server/robot/workcell_model.h"
#include "server/rpc/robot_run.h"
#include "server/scene/physics_scene.h"
#include "server/scene/scene_robots.h"
#include "server/scene/scene_robots_contact.h"

namespace democap::rpc {

struct RunModel {
  // The catalog's assembly with the workcell's table (table_half_extents_m,
  // when set): the robot's stand stands where the cell says.
  scene::PhysicsAssemblyModel assembly;
  std::unique_ptr<scene::RobotSceneModel> robots;
  scene::PhysicsOptions options;  // substeps: one per control cycle
};

// InvalidArgument from MakeRobotSceneModel. `cell` must outlive the model.
// Each threaded step of `plan` with a reference in `insertions` and a
// FINE, SCREW, DEPART sequence in its robot's track becomes an insertion
// the controller corrects (scene_robots.h InsertionModel).
Result<std::unique_ptr<RunModel>> MakeRunModel(const scene::PhysicsAssemblyModel& source,
                                               const robot::WorkcellModel& cell,
                                               const democap::v1::RobotProgram& program,
                                               const democap::v1::AssemblyPlan& plan,
                                               const std::map<int, InsertionReference>& insertions,
                                               scene::PhysicsOptions options);

// Fed every tick of a run, in order, by one thread at a time (the run's
// tick); done() and ticks() may be read from any thread, Report() once the
// run's ticks are over.
class RunObserver {
 public:
  // `run` and `plan` must outlive the observer.
  RunObserver(const RunModel& run, const democap::v1::AssemblyPlan& plan);
  void Observe(const democap::v1::Frame& frame, const scene::PhysicsScene& scene,
               double compute_ms);
  bool done() const { return done_at_ >= 0; }
  int64_t done_at() const { return done_at_; }  // the first tick the programs were done; -1
  int64_t ticks() const { return ticks_; }
  // Steps, collisions, ticks and the tick compute figures.
  democap::v1::RobotRunReport Report() const;

 private:
  struct StepWatch {
    int mate = -1;  // index into the model's mates
    int robot = -1;
    int64_t assembled = -1, refused = -1, slipped = -1, inserted = -1;
    bool grasped = false;
    // B against its desired pose in A's frame while the gripper held the
    // mate's part: the closest, the last tick's, and the last before the
    // mate was made (insertion for a threaded one: what the snap closed).
    struct Miss {
      double distance_m = 1e300, beta_deg = 0, gamma_deg = 0;
      Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  // current − desired, A's frame
      int64_t tick = -1;
    };
    Miss best, last, made;
    int first_collision = -1;  // index into collisions_
  };
  // The segment robot `robot` executes at `sample` (null before the first).
  const democap::v1::ProgramSegment* SegmentAt(int robot, int64_t sample) const;
  int StepOf(int robot, int64_t sample) const;
  // "; insertion corrected by ..." for a step the controller measured, else "".
  std::string Correction(int step) const;

  const RunModel& run_;
  const democap::v1::AssemblyPlan& plan_;
  std::vector<StepWatch> steps_;  // plan order
  std::vector<std::vector<std::pair<int64_t, int>>>
      segment_steps_;  // per robot: first sample, step
  std::vector<democap::v1::RunCollision> collisions_;
  std::map<std::tuple<int, int, int>, int> touching_;  // (robot, link, part) last tick -> collision
  // Robot–robot: the two robots' bodies checked each control cycle;
  // (robot, body, other, other body) last tick -> collision.
  void ObserveRobotPairs(const scene::SceneState& state, const scene::SceneRobots& robots,
                         const std::vector<int>& active, int64_t tick);
  std::unique_ptr<scene::RobotPairContacts> pairs_;
  std::map<std::tuple<int, int, int, int>, int> robots_touching_;
  std::vector<double> compute_ms_;
  std::vector<scene::InsertionCorrection> corrections_;  // the stage's, as last seen
  std::atomic<int64_t> ticks_ = 0;
  std::atomic<int64_t> done_at_ = -1;
};

// The run's SceneSimulator: the physics scene with the robot stage, each
// tick observed.
class RunScene final : public core::SceneSimulator {
 public:
  // `run` and `observer` must outlive the scene.
  RunScene(const RunModel& run, RunObserver* observer);
  void Step(const core::TickHands& hands, democap::v1::Frame* frame) override;
  const scene::PhysicsScene& scene() const { return scene_; }

 private:
  scene::PhysicsScene scene_;
  RunObserver* const observer_;
};

// The run as the model of a session: it owns the run's model, plan and
// observer, so a live session's scene (NewScene, once) never outlives them.
class RunAssemblyModel final : public core::AssemblyModel {
 public:
  RunAssemblyModel(const core::AssemblyModel& source, std::unique_ptr<RunModel> run,
                   democap::v1::AssemblyPlan plan);
  std::unique_ptr<core::SceneSimulator> NewScene(
      const core::SceneOverrides& overrides = {}) const override;
  const RunModel& run() const { return *run_; }
  RunObserver& observer() const { return *observer_; }

 private:
  std::unique_ptr<RunModel> run_;
  democap::v1::AssemblyPlan plan_;
  std::unique_ptr<RunObserver> observer_;
};

}  // namespace democap::rpc
