// The gross moves of one compile (issue 13 items 1-2; workcell paper §5.2:
// gross motion "cannot collide with anything in the real workcell"): per
// robot one CollisionWorld and one CSpaceRoadmap, built once, and per move
// the scene of that moment of the program — every part not held at its
// stored pose of the moment's tick, the parts the moving robot holds
// attached to its gripper, the other robots (links and gripper body) at
// their configurations with the parts they hold. Internal to compile.cc.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "server/common/status.h"
#include "server/robot/collision_world.h"
#include "server/robot/compile.h"
#include "server/robot/cspace_planner.h"
#include "server/robot/workcell_model.h"

namespace democap::robot {

// A part held by a robot's gripper, fixed to the TCP between close and open.
struct HeldPart {
  std::string name;
  Eigen::Isometry3d T_tcp_part = Eigen::Isometry3d::Identity();
};

// Where everything is at one moment of the program.
struct GrossMoment {
  int64_t tick = 0;                         // parts not held: their stored poses of this tick
  std::vector<Eigen::VectorXd> q;           // per robot; the mover's is its start
  std::vector<std::vector<HeldPart>> held;  // per robot
};

class GrossPlanner {
 public:
  // One collision world and roadmap per robot of `cell` (the roadmap's
  // milestones against the static scene: obstacles, table, self). Every
  // part the moments name must have a mesh in `meshes`. Kept by reference.
  static Result<std::unique_ptr<GrossPlanner>> Create(const WorkcellModel& cell,
                                                      const PartMeshes& meshes,
                                                      const PartPoseAt& poses,
                                                      const GrossCompileOptions& options);

  // Robot r from q0 to q1 in the scene of `now`: every control cycle of
  // `timing`, q0 first, q1 last, at rest at both. When q1 touches
  // something, the goal is another IK solution of its TCP pose that does
  // not (the wrist flipped, or from seeded restarts), if there is one. `note` gets what was
  // checked (planner, objects, edge resolution, checks). Errors:
  // PlanGrossMotion's (start/goal in collision naming the pair, no path
  // within the budget naming it), or the part pose callback's.
  Result<std::vector<Eigen::VectorXd>> Move(int r, const Eigen::VectorXd& q0,
                                            const Eigen::VectorXd& q1,
                                            const GrossMotionSettings& timing,
                                            const GrossMoment& now, std::string* note);

  // Robot r's states (with the parts it holds) against the other robots of
  // `now` only (for fine motion while they hold still): the first colliding
  // sample's index and what touches, or -1.
  int64_t FirstRobotContact(int r, const std::vector<Eigen::VectorXd>& samples,
                            const GrossMoment& now, std::string* what);

  // Robot r's states (with the parts it holds) in the whole scene of `now`,
  // as a gross move sees it: the first touching sample's index and what
  // touches, or -1 (a threaded step's grip search, compile_threaded.cc).
  Result<int64_t> FirstContact(int r, const std::vector<Eigen::VectorXd>& samples,
                               const GrossMoment& now, std::string* what);

  int64_t moves() const { return moves_; }
  int64_t checks() const { return checks_; }

 private:
  GrossPlanner(const WorkcellModel& cell, const PartMeshes& meshes, const PartPoseAt& poses,
               const GrossCompileOptions& options)
      : cell_(cell), meshes_(meshes), poses_(poses), options_(options) {}
  Status SetScene(int r, const GrossMoment& now, int* parts);
  void Carry(CollisionWorld& w, const std::vector<HeldPart>& held) const;

  const WorkcellModel& cell_;
  const PartMeshes& meshes_;
  const PartPoseAt& poses_;
  GrossCompileOptions options_;
  std::vector<std::unique_ptr<CollisionWorld>> worlds_;
  std::vector<std::unique_ptr<CSpaceRoadmap>> roadmaps_;
  std::unique_ptr<WorkcellModel> bare_;                      // the cell without obstacles and table
  std::vector<std::unique_ptr<CollisionWorld>> robot_only_;  // per robot, in bare_
  std::vector<double> travel_mm_;
  int64_t moves_ = 0, checks_ = 0;
};

}  // namespace democap::robot
