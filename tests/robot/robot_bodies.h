// The robot tests' own FCL bodies of a workcell's robot (written apart from
// the server's: server/robot/collision_world.cc, server/scene/
// scene_robots_contact.cc): one BVH per link mesh (in its link's frame) and
// the gripper body, a box from the flange to the fingers' base along the
// TCP's approach, across the open stroke and both fingers. Used to check
// two robots apart (or touching) at given joints.
#pragma once

#include <fcl/fcl.h>

#include <algorithm>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "server/robot/workcell_model.h"

namespace democap::e2e {

struct TestRobotBodies {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> bodies;
  std::vector<int> link;  // index into LinkPoses
  std::vector<Eigen::Isometry3d> T_link_body;
  std::vector<std::string> name;  // the link's, or "gripper"

  // At T_x_link (LinkPoses' order, any common frame x).
  void Place(const std::vector<Eigen::Isometry3d>& poses) {
    for (size_t i = 0; i < bodies.size(); ++i) {
      const Eigen::Isometry3d P = poses[static_cast<size_t>(link[i])] * T_link_body[i];
      bodies[i]->setTransform(P.linear(), P.translation());
      bodies[i]->computeAABB();
    }
  }
};

// Robot r of `cell`.
inline TestRobotBodies MakeTestRobotBodies(const robot::WorkcellModel& cell, int r) {
  TestRobotBodies out;
  const robot::RobotKinematics& k = cell.robots[static_cast<size_t>(r)];
  for (const robot::LinkMesh& lm : k.link_meshes()) {
    auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Vector3d> v(lm.mesh.vertices_m.begin(), lm.mesh.vertices_m.end());
    std::vector<fcl::Triangle> t;
    for (const auto& f : lm.mesh.triangles) t.emplace_back(f[0], f[1], f[2]);
    bvh->beginModel();
    bvh->addSubModel(v, t);
    bvh->endModel();
    out.bodies.push_back(std::make_unique<fcl::CollisionObjectd>(bvh));
    out.link.push_back(static_cast<int>(
        std::find(k.link_names().begin(), k.link_names().end(), lm.link) - k.link_names().begin()));
    out.T_link_body.push_back(Eigen::Isometry3d::Identity());
    out.name.push_back(lm.link);
  }
  const auto& g = cell.spec.robots(r).gripper();
  const double depth = k.T_flange_tcp().translation().norm() - g.finger_length_m();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = k.T_flange_tcp().linear();
  T.translate(Eigen::Vector3d(0, 0, depth / 2));
  out.bodies.push_back(std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(
      std::max(2 * g.finger_width_m(), 0.02), g.stroke_m() + 2 * g.finger_width_m(), depth)));
  out.link.push_back(static_cast<int>(k.link_names().size()) - 1);  // the flange
  out.T_link_body.push_back(T);
  out.name.push_back("gripper");
  return out;
}

// The (a's body name, b's body name) pairs touching, both placed.
inline std::set<std::pair<std::string, std::string>> TouchingBodies(const TestRobotBodies& a,
                                                                    const TestRobotBodies& b) {
  std::set<std::pair<std::string, std::string>> out;
  for (size_t i = 0; i < a.bodies.size(); ++i)
    for (size_t j = 0; j < b.bodies.size(); ++j) {
      fcl::CollisionRequestd req;
      fcl::CollisionResultd res;
      if (fcl::collide(a.bodies[i].get(), b.bodies[j].get(), req, res) > 0)
        out.insert({a.name[i], b.name[j]});
    }
  return out;
}

}  // namespace democap::e2e
