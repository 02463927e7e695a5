// What a robot can hit in its workcell (issue 13 item 1; workcell paper
// §5.2: "all of the physical objects present in the workcell of the real
// robot"), as FCL 0.7 collision objects: the robot's link meshes (OBBRSS
// bounding-volume hierarchies, posed by forward kinematics), the workcell's
// obstacles (boxes or meshes), the assembly's table, parts at their poses, a
// part carried by the gripper, other robots' links at given configurations,
// and the robot's own links against each other.
//
// Self-collision: a link is never checked against its parent or child
// (adjacent links share a joint), nor against any link it already touches at
// the home or at the zero configuration (the meshes of the KR5 overlap where
// joints' housings nest; see excluded_pairs()). A carried part is not checked
// against the last link (the flange, which holds it) nor the gripper body.
// Links that no joint moves (the KR5's base_link, bolted to the table) are
// not checked against the static scene: they stand on it.
//
// Broadphase: the static scene (obstacles, table, parts, other robots) sits
// in one fcl::DynamicAABBTreeCollisionManagerd. Each moving object has a
// pre-check box (its mesh's bounding box in its own frame, posed with it):
// the tree is queried with the box's world AABB, the box is tested against
// each candidate, and only when the box touches it does the exact mesh
// check (OBBRSS BVH) run. Link-link pairs: world AABBs, then boxes, then
// meshes. A free box proves a free mesh, so the answer is the mesh's.
//
// Building is not thread-safe; once built, Check() mutates the link objects'
// poses, so one CollisionWorld serves one thread at a time (copy-free
// parallelism: build one world per thread).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "server/common/status.h"
#include "server/geometry/mesh.h"
#include "server/robot/kinematics.h"
#include "server/robot/workcell_model.h"

namespace democap::robot {

// One pair in contact: `a` is always one of the robot's links (or the
// carried part), `b` what it touches ("obstacle \"box\"", "table",
// "part \"wing\"", "link \"kr5/elbow\"", ...).
struct Contact {
  std::string a;
  std::string b;
};

struct CollisionReport {
  bool in_collision() const { return !contacts.empty(); }
  std::vector<Contact> contacts;  // empty: collision-free
  // "link \"forearm\" touches obstacle \"wall\"; ..." (empty when free).
  std::string Describe() const;
};

// The gripper body (the URDF has none): a box from the flange along the
// TCP's approach axis up to where the fingers start, across the open stroke
// plus both fingers; half extents and T_flange_box. None when the fingers
// reach back to the flange. The fingers themselves are not modelled.
std::optional<std::pair<Eigen::Vector3d, Eigen::Isometry3d>> GripperBox(
    const RobotKinematics& robot, const democap::v1::GripperSpec& gripper);

class CollisionWorld {
 public:
  // The robot spec.robots[robot_index] of `cell` (kept by reference: it must
  // outlive the world), the cell's obstacles (mesh files relative to
  // cell.folder) and the table (spec.table_half_extents_m in the fixture
  // frame, its top at y = 0; none when the extents are zero). NotFound or
  // InvalidArgument naming the obstacle for a mesh that does not load.
  static Result<std::unique_ptr<CollisionWorld>> Build(const WorkcellModel& cell, int robot_index);
  ~CollisionWorld();
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  // Static scene additions (before the first Check, or call again later:
  // the broadphase is rebuilt lazily). `name` appears in reports.
  void AddPart(const std::string& name, const geometry::TriangleMesh& mesh,
               const Eigen::Isometry3d& T_cell_part);
  void AddBox(const std::string& name, const Eigen::Vector3d& half_extents_m,
              const Eigen::Isometry3d& T_cell_box);
  // Another robot's links at configuration q (a static obstacle for this
  // plan), with its gripper body when `gripper` is given.
  void AddRobot(const RobotKinematics& other, const Eigen::VectorXd& q,
                const democap::v1::GripperSpec* gripper = nullptr);
  // Removes every part added by AddPart (obstacles, table and robots stay):
  // for the next moment of the program, when parts have moved.
  void ClearParts();
  // Removes every robot added by AddRobot (for the other robot's next pose).
  void ClearRobots();
  // A part held by the gripper: it moves with the TCP (T_tcp_part fixed).
  void SetCarriedPart(const std::string& name, const geometry::TriangleMesh& mesh,
                      const Eigen::Isometry3d& T_tcp_part);
  void ClearCarriedPart();

  const RobotKinematics& robot() const { return robot_; }
  // Robot link pairs (link names) never checked against each other, each
  // with why: "adjacent", "touching at home", "touching at zero".
  struct ExcludedPair {
    std::string a, b, reason;
  };
  const std::vector<ExcludedPair>& excluded_pairs() const { return excluded_; }

  // True when q is free of collision (stops at the first contact).
  bool IsValid(const Eigen::VectorXd& q);
  // Every contact at q (all pairs, for error messages).
  CollisionReport Check(const Eigen::VectorXd& q);
  // Narrowphase checks done so far (link-vs-object or link-vs-link pairs
  // that passed the broadphase), and IsValid/Check calls.
  int64_t narrowphase_checks() const { return narrowphase_; }
  // Changes with every change of what the robot can hit (parts, boxes,
  // robots, the carried part): caches of validity compare it.
  int64_t generation() const { return generation_; }
  int64_t queries() const { return queries_; }

  struct Impl;

 private:
  CollisionWorld(const WorkcellModel& cell, int robot_index);
  bool Run(const Eigen::VectorXd& q, bool first_only, CollisionReport* report);

  const RobotKinematics& robot_;
  std::unique_ptr<Impl> impl_;
  std::vector<ExcludedPair> excluded_;
  int64_t narrowphase_ = 0;
  int64_t queries_ = 0;
  int64_t generation_ = 0;
};

}  // namespace democap::robot
