// Collision-free gross motion in the robot's configuration space (workcell
// paper §5.2; issue 13 items 1-2): OMPL 1.5 plans a joint path from q_start
// to q_goal in a RealVectorStateSpace bounded by the URDF's joint limits,
// every state and every edge (at a stated resolution) checked by a
// CollisionWorld; the path is shortcut, then timed rest to rest along each
// straight joint-space piece (server/robot/gross_motion.h's timing: joint
// speed and acceleration limits and the tool's speed) and sampled at the
// control cycle. Rest at both ends: it joins the fine motion's approach and
// departure points, which are at rest.
//
// Two ways to find the path:
//  - direct: RRTConnect (bidirectional RRT) per query;
//  - roadmap: a CSpaceRoadmap built once for a workcell (the paper's
//    "transforms [the obstacles] into ... configuration space" once and then
//    "validates that these two configurations are actually connected"):
//    seeded collision-free milestones joined to their k nearest neighbours,
//    edges checked lazily (only those on a candidate shortest path, results
//    cached across queries); a query connects start and goal to the graph,
//    runs A*, and falls back to RRTConnect when the graph fails.
//
// Reproducible: sampling uses std::mt19937 seeded by the options (OMPL's
// global RNG is not used for sampling), shortcutting is deterministic.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "server/common/status.h"
#include "server/robot/collision_world.h"
#include "server/robot/gross_motion.h"
#include "server/robot/kinematics.h"

namespace democap::robot {

struct GrossPlanOptions {
  uint32_t seed = 1;
  double time_budget_s = 1.0;  // wall time for the search (RRTConnect's and the roadmap's)
  // Edge checks: states along a straight joint-space edge are checked at
  // most this far apart (Euclidean norm over all joints, radians). See
  // EdgeCheckTravel for the resulting worst-case travel of any robot point.
  double edge_resolution_rad = 0.02;
  GrossMotionSettings timing;  // cycle, joint speed fraction and acceleration, tool speed
};

struct GrossPath {
  std::vector<Eigen::VectorXd> waypoints;  // the simplified path, q_start ... q_goal
  std::vector<Eigen::VectorXd> samples;    // every control cycle, q_start ... q_goal
  int64_t collision_checks = 0;            // CollisionWorld queries (states)
  double planning_time_s = 0;              // search + shortcutting (wall)
  bool from_roadmap = false;
};

// Worst-case travel (metres) of any point of the robot's links (and tool,
// out to the TCP) between two consecutive edge checks `step_rad` apart: a
// point at distance r_j from joint j's axis moves at most r_j |Δq_j|, so
// travel <= step · sqrt(Σ r_j²) with r_j bounded by the chain's lengths from
// joint j to the farthest mesh vertex or the TCP.
double EdgeCheckTravel(const RobotKinematics& robot, double step_rad);

class CSpaceRoadmap;

// JointSpaceMove's inputs plus the world (server/robot/compile.cc can call
// it in JointSpaceMove's place): a collision-free gross move from q0 to q1,
// timed by `settings`, every control cycle from q0 (first) to q1 (last).
// `world` must be built for `robot` (InvalidArgument otherwise); its static
// scene must hold the parts at their poses for this moment of the program.
// Errors as PlanGrossMotion's.
Result<std::vector<Eigen::VectorXd>> CheckedGrossMove(
    const RobotKinematics& robot, const Eigen::VectorXd& q0, const Eigen::VectorXd& q1,
    const GrossMotionSettings& settings, CollisionWorld& world, CSpaceRoadmap* roadmap = nullptr);

// Plans from q_start to q_goal. `roadmap` may be null (direct RRTConnect).
// Errors:
//   InvalidArgument     sizes, or a configuration outside the joint limits
//                       (names the joint);
//   FailedPrecondition  start or goal in collision, naming which links touch
//                       what ("gross motion: start in collision: link
//                       \"palm\" touches obstacle \"wall\"");
//   FailedPrecondition  no path within the budget (names the budget and the
//                       checks made; status.h has no DEADLINE_EXCEEDED).
Result<GrossPath> PlanGrossMotion(CollisionWorld& world, const Eigen::VectorXd& q_start,
                                  const Eigen::VectorXd& q_goal, const GrossPlanOptions& options,
                                  CSpaceRoadmap* roadmap = nullptr);

// A probabilistic roadmap of one CollisionWorld's free space. Its caches
// (milestones' and edges' validity) hold for the world's generation; when
// the world changes (parts added or cleared, a carried part) they are
// dropped and milestones are re-checked lazily as paths use them.
class CSpaceRoadmap {
 public:
  // `milestones` collision-free samples (seeded), each joined to its
  // `neighbours` nearest (joint-space Euclidean); edges are not checked yet.
  static std::unique_ptr<CSpaceRoadmap> Build(CollisionWorld& world, int milestones, int neighbours,
                                              uint32_t seed);
  ~CSpaceRoadmap();
  int milestones() const;
  int64_t build_checks() const { return build_checks_; }

  struct Impl;
  Impl* impl() { return impl_.get(); }

 private:
  CSpaceRoadmap();
  std::unique_ptr<Impl> impl_;
  int64_t build_checks_ = 0;
};

}  // namespace democap::robot
