// Collision world and C-space gross-motion planner (issue 13 items 1-2) on
// kr5-cell with a wall between a pick area and the fixture. The dense check
// here is written independently: FCL objects of its own, not CollisionWorld.
#include <cmath>
#include <memory>

#include <fcl/fcl.h>
#include <gtest/gtest.h>

#include "server/robot/cspace_planner.h"
#include "tests/robot/robot_test_util.h"

namespace democap::robot {
namespace {

using testing::Kr5Cell;

void AddBoxObstacle(WorkcellModel* cell, const std::string& name, const Eigen::Vector3d& centre,
                    const Eigen::Vector3d& half) {
  auto* o = cell->spec.add_obstacles();
  o->set_name(name);
  o->mutable_pose()->mutable_position_m()->set_x(centre.x());
  o->mutable_pose()->mutable_position_m()->set_y(centre.y());
  o->mutable_pose()->mutable_position_m()->set_z(centre.z());
  o->mutable_pose()->mutable_orientation()->set_w(1);
  o->mutable_box_half_extents_m()->set_x(half.x());
  o->mutable_box_half_extents_m()->set_y(half.y());
  o->mutable_box_half_extents_m()->set_z(half.z());
}

// The wall of the benchmark: 4 cm thick, 24 cm tall, 30 cm deep, between
// x = +0.2 (pick) and x = -0.2 (place), the airplane kit's reach.
const Eigen::Vector3d kWallCentre(0, 0.12, 0.0), kWallHalf(0.02, 0.12, 0.15);

// A tool-down configuration (home's orientation) with the TCP at p.
Eigen::VectorXd ToolAt(const RobotKinematics& r, const Eigen::Vector3d& p) {
  Eigen::Isometry3d T = r.Fk(r.home());
  T.translation() = p;
  auto q = r.Ik(T, r.home(), IkOptions{.seed = 3, .time_budget_s = 1.0});
  EXPECT_TRUE(q.ok()) << q.status().message();
  return q.ok() ? *q : r.home();
}

// The test's own dense check: every link mesh as an OBBRSS BVH against
// every box obstacle and the table, FCL directly.
class DenseChecker {
 public:
  explicit DenseChecker(const WorkcellModel& cell) : robot_(cell.robots[0]) {
    for (const LinkMesh& lm : robot_.link_meshes()) {
      auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
      std::vector<fcl::Vector3d> v(lm.mesh.vertices_m.begin(), lm.mesh.vertices_m.end());
      std::vector<fcl::Triangle> t;
      for (const auto& f : lm.mesh.triangles) t.emplace_back(f[0], f[1], f[2]);
      bvh->beginModel();
      bvh->addSubModel(v, t);
      bvh->endModel();
      if (lm.link == "base_link") continue;  // bolted to the table top
      int index = 0;
      while (robot_.link_names()[index] != lm.link) ++index;
      links_.push_back({index, std::make_unique<fcl::CollisionObjectd>(bvh)});
    }
    for (const auto& o : cell.spec.obstacles()) {
      const auto& h = o.box_half_extents_m();
      const auto& p = o.pose().position_m();
      boxes_.push_back(std::make_unique<fcl::CollisionObjectd>(
          std::make_shared<fcl::Boxd>(2 * h.x(), 2 * h.y(), 2 * h.z()), Eigen::Matrix3d::Identity(),
          Eigen::Vector3d(p.x(), p.y(), p.z())));
    }
    // The gripper body as docs/robot-gross-motion.md describes it.
    const auto& g = cell.spec.robots(0).gripper();
    gripper_depth_ = robot_.T_flange_tcp().translation().norm() - g.finger_length_m();
    gripper_ = std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Boxd>(2 * std::max(g.finger_width_m(), 0.01),
                                    g.stroke_m() + 2 * g.finger_width_m(), gripper_depth_));
    const auto& t = cell.spec.table_half_extents_m();
    boxes_.push_back(std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Boxd>(2 * t.x(), 2 * t.y(), 2 * t.z()), Eigen::Matrix3d::Identity(),
        Eigen::Vector3d(0, -t.y(), 0)));
  }
  // Index of the first sample in collision, or -1.
  int FirstCollision(const std::vector<Eigen::VectorXd>& samples) {
    for (size_t k = 0; k < samples.size(); ++k) {
      const auto poses = robot_.LinkPoses(samples[k]);
      Eigen::Isometry3d Tg = poses.back();
      Tg.linear() = Tg.linear() * robot_.T_flange_tcp().linear();
      Tg.translate(Eigen::Vector3d(0, 0, 0.5 * gripper_depth_));
      gripper_->setTransform(Tg.linear(), Tg.translation());
      for (auto& box : boxes_) {
        fcl::CollisionRequestd req;
        fcl::CollisionResultd res;
        if (fcl::collide(gripper_.get(), box.get(), req, res) > 0) return static_cast<int>(k);
      }
      for (auto& [index, obj] : links_) {
        obj->setTransform(poses[index].linear(), poses[index].translation());
        for (auto& box : boxes_) {
          fcl::CollisionRequestd req;
          fcl::CollisionResultd res;
          if (fcl::collide(obj.get(), box.get(), req, res) > 0) return static_cast<int>(k);
        }
      }
    }
    return -1;
  }

 private:
  const RobotKinematics& robot_;
  std::vector<std::pair<int, std::unique_ptr<fcl::CollisionObjectd>>> links_;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> boxes_;
  std::unique_ptr<fcl::CollisionObjectd> gripper_;
  double gripper_depth_ = 0;
};

class GrossPlannerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto c = Kr5Cell();
    ASSERT_TRUE(c.ok()) << c.status().message();
    cell_ = std::move(*c);
    // A table ending 0.2 m short of the stand, as these tests were written
    // for (kr5-cell's reaches within 89 mm of the arm at home).
    cell_.spec.mutable_table_half_extents_m()->set_z(0.2);
    AddBoxObstacle(&cell_, "wall", kWallCentre, kWallHalf);
    auto w = CollisionWorld::Build(cell_, 0);
    ASSERT_TRUE(w.ok()) << w.status().message();
    world_ = std::move(*w);
    const RobotKinematics& r = cell_.robots[0];
    q_pick_ = ToolAt(r, {0.2, 0.06, 0.0});
    q_place_ = ToolAt(r, {-0.2, 0.06, 0.0});
  }
  WorkcellModel cell_;
  std::unique_ptr<CollisionWorld> world_;
  Eigen::VectorXd q_pick_, q_place_;
};

TEST_F(GrossPlannerTest, SelfPairsExcludeAdjacentAndHomeContacts) {
  int adjacent = 0;
  for (const auto& p : world_->excluded_pairs()) {
    std::cout << "excluded: " << p.a << " - " << p.b << " (" << p.reason << ")\n";
    adjacent += p.reason == "adjacent";
  }
  // 7 meshed links (base_link .. palm) and the gripper: 7 adjacent pairs.
  EXPECT_EQ(adjacent, 7);
  // Home touches nothing, the wall included (the stand holds the arm at
  // home above it).
  for (const Contact& ct : world_->Check(cell_.robots[0].home()).contacts) {
    ADD_FAILURE() << ct.a << " touches " << ct.b << " at home";
  }
  EXPECT_TRUE(world_->IsValid(cell_.robots[0].home()))
      << world_->Check(cell_.robots[0].home()).Describe();
}

TEST_F(GrossPlannerTest, PathAroundTheWallIsFreeWithinLimitsAndAtRest) {
  const RobotKinematics& r = cell_.robots[0];
  DenseChecker dense(cell_);
  // The straight joint-space move (issue 12's) hits the wall: the planner is needed.
  auto line = JointSpaceMove(r, q_pick_, q_place_, GrossMotionSettings{});
  ASSERT_TRUE(line.ok());
  EXPECT_GE(dense.FirstCollision(*line), 0);

  GrossPlanOptions o;
  auto path = PlanGrossMotion(*world_, q_pick_, q_place_, o);
  ASSERT_TRUE(path.ok()) << path.status().message();
  const auto& s = path->samples;
  ASSERT_GE(s.size(), 3u);
  EXPECT_EQ(dense.FirstCollision(s), -1);
  EXPECT_GT(path->collision_checks, 0);
  std::cout << path->waypoints.size() << " waypoints, " << s.size() << " samples, "
            << path->collision_checks << " checks, " << path->planning_time_s * 1e3 << " ms\n";
  // Exactly at the ends, at rest there (the first and last steps are the
  // trapezoid's slowest: below one cycle's acceleration).
  EXPECT_EQ(s.front(), q_pick_);
  EXPECT_EQ(s.back(), q_place_);
  const double dt = o.timing.cycle_s;
  for (int j = 0; j < r.dof(); ++j) {
    const JointLimit& l = r.limits()[j];
    const double v_max = o.timing.joint_speed_fraction * l.velocity;
    const double a_max = v_max / o.timing.joint_accel_time_s;
    EXPECT_LE(std::abs(s[1][j] - s[0][j]) / dt, a_max * dt + 1e-9) << l.joint;
    EXPECT_LE(std::abs(s.back()[j] - s[s.size() - 2][j]) / dt, a_max * dt + 1e-9) << l.joint;
    for (size_t k = 0; k < s.size(); ++k) {
      ASSERT_GE(s[k][j], l.lower) << l.joint << " sample " << k;
      ASSERT_LE(s[k][j], l.upper) << l.joint << " sample " << k;
      if (k >= 1) {
        ASSERT_LE(std::abs(s[k][j] - s[k - 1][j]) / dt, v_max * (1 + 1e-9)) << k;
      }
      if (k >= 2) {
        const double acc = std::abs(s[k][j] - 2 * s[k - 1][j] + s[k - 2][j]) / (dt * dt);
        ASSERT_LE(acc, a_max * (1 + 1e-6) + 1e-9) << l.joint << " sample " << k;
      }
    }
  }
}

TEST_F(GrossPlannerTest, SeededPlanIsReproducible) {
  GrossPlanOptions o;
  o.seed = 42;
  auto a = PlanGrossMotion(*world_, q_pick_, q_place_, o);
  auto b = PlanGrossMotion(*world_, q_pick_, q_place_, o);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->waypoints.size(), b->waypoints.size());
  for (size_t i = 0; i < a->waypoints.size(); ++i) EXPECT_EQ(a->waypoints[i], b->waypoints[i]);
  EXPECT_EQ(a->samples.size(), b->samples.size());
  EXPECT_EQ(a->collision_checks, b->collision_checks);
}

TEST_F(GrossPlannerTest, CheckedGrossMoveTakesJointSpaceMovesInputs) {
  GrossMotionSettings gs;
  auto m = CheckedGrossMove(cell_.robots[0], q_pick_, q_place_, gs, *world_);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->front(), q_pick_);
  EXPECT_EQ(m->back(), q_place_);
  DenseChecker dense(cell_);
  EXPECT_EQ(dense.FirstCollision(*m), -1);
  RobotKinematics copy = cell_.robots[0];  // not the world's robot
  EXPECT_EQ(CheckedGrossMove(copy, q_pick_, q_place_, gs, *world_).status().code(),
            Code::kInvalidArgument);
}

TEST_F(GrossPlannerTest, RoadmapPathIsFreeToo) {
  auto roadmap = CSpaceRoadmap::Build(*world_, 300, 10, 7);
  ASSERT_GT(roadmap->milestones(), 250);
  DenseChecker dense(cell_);
  auto path = PlanGrossMotion(*world_, q_pick_, q_place_, GrossPlanOptions{}, roadmap.get());
  ASSERT_TRUE(path.ok()) << path.status().message();
  EXPECT_EQ(dense.FirstCollision(path->samples), -1);
  EXPECT_EQ(path->samples.back(), q_place_);
}

TEST_F(GrossPlannerTest, RoadmapForgetsItsCachesWhenTheWorldChanges) {
  auto roadmap = CSpaceRoadmap::Build(*world_, 300, 10, 7);
  auto first = PlanGrossMotion(*world_, q_pick_, q_place_, GrossPlanOptions{}, roadmap.get());
  ASSERT_TRUE(first.ok()) << first.status().message();
  // A box where the first path's wrist passed halfway.
  const Eigen::VectorXd mid = first->samples[first->samples.size() / 2];
  world_->AddBox(
      "late", {0.04, 0.04, 0.04},
      Eigen::Isometry3d(Eigen::Translation3d(cell_.robots[0].LinkPoses(mid)[6].translation())));
  ASSERT_FALSE(world_->IsValid(mid));
  auto second = PlanGrossMotion(*world_, q_pick_, q_place_, GrossPlanOptions{}, roadmap.get());
  ASSERT_TRUE(second.ok()) << second.status().message();
  for (size_t k = 0; k < second->samples.size(); ++k) {
    ASSERT_TRUE(world_->IsValid(second->samples[k])) << "sample " << k;
  }
}

TEST_F(GrossPlannerTest, StartInCollisionNamesTheLinkAndTheObstacle) {
  // A probe box around the wrist at the pick configuration.
  const auto poses = cell_.robots[0].LinkPoses(q_pick_);
  AddBoxObstacle(&cell_, "probe", poses[6].translation(), {0.03, 0.03, 0.03});
  auto w = CollisionWorld::Build(cell_, 0);
  ASSERT_TRUE(w.ok());
  auto path = PlanGrossMotion(**w, q_pick_, q_place_, GrossPlanOptions{});
  ASSERT_FALSE(path.ok());
  EXPECT_EQ(path.status().code(), Code::kFailedPrecondition);
  EXPECT_NE(path.status().message().find("start in collision"), std::string::npos);
  EXPECT_NE(path.status().message().find("link \"wrist\" touches obstacle \"probe\""),
            std::string::npos)
      << path.status().message();
}

TEST_F(GrossPlannerTest, WalledOffGoalGivesNoPathWithTheBudget) {
  // The plane x = 0 between pick (x > 0) and place (x < 0) walled off
  // everywhere but a column around joint 1's axis just large enough for the
  // shoulder: the arm beyond the shoulder (the bicep alone is ~0.3 m long)
  // cannot pass through it, and joint 1 cannot swing the arm round the back
  // without crossing the plane either.
  const RobotKinematics& r = cell_.robots[0];
  // Pick and place turned further from the plane (joint 1).
  const double away = q_place_[0] > q_pick_[0] ? 1 : -1;
  Eigen::VectorXd start = q_pick_, goal = q_place_;
  start[0] -= 0.6 * away;
  goal[0] += 0.6 * away;
  // The column: around the shoulder and the bicep's root where it crosses
  // the plane (|x| < 3 cm) at start or goal, 1 cm clear.
  int shoulder = 0;
  while (r.link_names()[shoulder] != "shoulder") ++shoulder;
  const Eigen::Vector3d axis = r.LinkPoses(start)[shoulder].translation();
  double radius = 0, top = 0;
  for (const Eigen::VectorXd& q : {start, goal}) {
    const auto poses = r.LinkPoses(q);
    for (const LinkMesh& lm : r.link_meshes()) {
      if (lm.link != "shoulder" && lm.link != "bicep") continue;
      const int i = lm.link == "shoulder" ? shoulder : shoulder + 1;
      for (const Eigen::Vector3d& v : lm.mesh.vertices_m) {
        const Eigen::Vector3d p = poses[i] * v;
        if (lm.link == "bicep" && std::abs(p.x()) > 0.03) continue;
        radius = std::max(radius, std::hypot(p.x() - axis.x(), p.z() - axis.z()));
        top = std::max(top, p.y());
      }
    }
  }
  const double r0 = radius + 0.01, y_top = top + 0.01, t = 0.005;
  std::cout << "column radius " << r0 << " m, top y " << y_top << " m\n";
  WorkcellModel cell = cell_;
  AddBoxObstacle(&cell, "wall-front", {0, 0.75, 0.5 * (axis.z() + r0 + 1.5)},
                 {t, 0.75, 0.5 * (1.5 - axis.z() - r0)});
  AddBoxObstacle(&cell, "wall-back", {0, 0.75, 0.5 * (axis.z() - r0 - 1.5)},
                 {t, 0.75, 0.5 * (1.5 + axis.z() - r0)});
  AddBoxObstacle(&cell, "wall-top", {0, 0.5 * (y_top + 1.5), axis.z()},
                 {t, 0.5 * (1.5 - y_top), r0});
  auto world = CollisionWorld::Build(cell, 0);
  ASSERT_TRUE(world.ok());
  ASSERT_TRUE((*world)->IsValid(start)) << (*world)->Check(start).Describe();
  ASSERT_TRUE((*world)->IsValid(goal)) << (*world)->Check(goal).Describe();
  GrossPlanOptions o;
  o.time_budget_s = 0.5;
  auto path = PlanGrossMotion(**world, start, goal, o);
  ASSERT_FALSE(path.ok()) << "a path through the column of radius " << r0 << " m";
  EXPECT_EQ(path.status().code(), Code::kFailedPrecondition);
  EXPECT_NE(path.status().message().find("no collision-free path found within the budget of 0.5"),
            std::string::npos)
      << path.status().message();
}

// kr5-cell as shipped: its stand clears the table (ShippedWorkcells.
// Kr5ClearsTheTableAtHome measures 89 mm from the link meshes, the base's
// own, which stands beside it), and the collision world, from its own BVHs,
// agrees that home touches nothing. With the table grown 20 cm towards the
// stand, under the arm, and raised 10 cm (with the fixture on it) to the
// shoulder's height, the arm at home is in it: the check sees the table
// where it is.
TEST(Kr5Cell, HomeIsFreeAndATableRaisedUnderTheArmIsSeen) {
  auto c = Kr5Cell();
  ASSERT_TRUE(c.ok());
  auto w = CollisionWorld::Build(*c, 0);
  ASSERT_TRUE(w.ok());
  const RobotKinematics& r = c->robots[0];
  const CollisionReport rep = (*w)->Check(r.home());
  EXPECT_FALSE(rep.in_collision()) << rep.Describe();

  WorkcellModel raised = *c;
  raised.T_cell_fixture.pretranslate(Eigen::Vector3d(0, 0.10, 0));
  auto* half = raised.spec.mutable_table_half_extents_m();
  half->set_z(half->z() + 0.20);
  auto wr = CollisionWorld::Build(raised, 0);
  ASSERT_TRUE(wr.ok());
  const CollisionReport raised_rep = (*wr)->Check(r.home());
  EXPECT_TRUE(raised_rep.in_collision());
  std::cout << "kr5-cell at home with the table 20 cm longer and 10 cm higher: "
            << raised_rep.Describe() << "\n";
}

TEST(EdgeCheckTravel, Kr5BoundAtTheDefaultResolution) {
  auto c = Kr5Cell();
  ASSERT_TRUE(c.ok());
  const double travel = EdgeCheckTravel(c->robots[0], 0.02);
  std::cout << "worst-case point travel per 0.02 rad edge step: " << travel * 1e3 << " mm\n";
  EXPECT_GT(travel, 0.005);
  EXPECT_LT(travel, 0.05);
}

}  // namespace
}  // namespace democap::robot
