// Gross motion in the compile (issue 13 items 1, 2, 6): the airplane
// demonstrated by the scripted hand in-process, compiled for kr5-cell and
// the variant kr5-obstacle. Every gross segment is checked at every control
// cycle by an FCL check written here (its own fcl objects, not
// CollisionWorld): link meshes and the gripper body against the table, the
// cell's box obstacles and every part at its stored pose of that moment,
// the held parts with the TCP, and non-adjacent link pairs.
#include <algorithm>
#include <cmath>
#include <memory>
#include <set>

#include <fcl/fcl.h>
#include <gtest/gtest.h>

#include "server/core/transforms.h"
#include "server/robot/compile.h"
#include "server/robot/gripper.h"
#include "server/robot/gross_motion.h"
#include "server/robot/workcell_loader.h"
#include "tests/robot/robot_test_plan.h"
#include "tests/robot/robot_test_util.h"

namespace democap::robot {
namespace {

namespace v1 = democap::v1;
using analysis::FromTransform4x4;
using Obj = std::unique_ptr<fcl::CollisionObjectd>;

std::shared_ptr<fcl::CollisionGeometryd> Bvh(const geometry::TriangleMesh& m) {
  auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v(m.vertices_m.begin(), m.vertices_m.end());
  std::vector<fcl::Triangle> t;
  for (const auto& f : m.triangles) t.emplace_back(f[0], f[1], f[2]);
  bvh->beginModel();
  bvh->addSubModel(v, t);
  bvh->endModel();
  return bvh;
}

bool Touch(const fcl::CollisionObjectd* a, const fcl::CollisionObjectd* b) {
  fcl::CollisionRequestd req;
  fcl::CollisionResultd res;
  return fcl::collide(a, b, req, res) > 0;
}

Eigen::VectorXd Q(const v1::TrajectorySample& s) {
  Eigen::VectorXd q(s.position_size());
  for (int j = 0; j < q.size(); ++j) q[j] = s.position(j);
  return q;
}

void SetPose(fcl::CollisionObjectd* o, const Eigen::Isometry3d& T) {
  o->setTransform(T.linear(), T.translation());
  o->computeAABB();
}

// The test's own check of robot 0 of a cell: what the docs say the robot
// can hit (docs/robot-gross-motion.md), built from FCL directly.
class IndependentCheck {
 public:
  IndependentCheck(const WorkcellModel& cell, const PartMeshes& meshes)
      : cell_(cell), robot_(cell.robots[0]) {
    const auto& names = robot_.link_names();
    for (int i = 0; i < static_cast<int>(names.size()); ++i) {
      geometry::TriangleMesh merged;
      for (const LinkMesh& lm : robot_.link_meshes()) {
        if (lm.link != names[i]) continue;
        const int base = static_cast<int>(merged.vertices_m.size());
        merged.vertices_m.insert(merged.vertices_m.end(), lm.mesh.vertices_m.begin(),
                                 lm.mesh.vertices_m.end());
        for (const auto& f : lm.mesh.triangles) {
          merged.triangles.push_back(f + Eigen::Vector3i::Constant(base));
        }
      }
      if (merged.triangles.empty()) continue;
      links_.push_back(
          {i, Eigen::Isometry3d::Identity(), std::make_unique<fcl::CollisionObjectd>(Bvh(merged))});
    }
    // The gripper body: flange to where the fingers start, along the TCP's z.
    const auto& g = cell.spec.robots(0).gripper();
    const double depth = robot_.T_flange_tcp().translation().norm() - g.finger_length_m();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = robot_.T_flange_tcp().linear();
    T.translate(Eigen::Vector3d(0, 0, 0.5 * depth));
    links_.push_back({static_cast<int>(names.size()) - 1, T,
                      std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(
                          2 * std::max(g.finger_width_m(), 0.01),
                          g.stroke_m() + 2 * g.finger_width_m(), depth))});
    // Static boxes: obstacles and the table (top at the fixture's y = 0).
    for (const auto& o : cell.spec.obstacles()) {
      const auto& h = o.box_half_extents_m();
      statics_.push_back(std::make_unique<fcl::CollisionObjectd>(
          std::make_shared<fcl::Boxd>(2 * h.x(), 2 * h.y(), 2 * h.z())));
      SetPose(statics_.back().get(), core::ToEigen(o.pose()));
    }
    const auto& t = cell.spec.table_half_extents_m();
    statics_.push_back(std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Boxd>(2 * t.x(), 2 * t.y(), 2 * t.z())));
    SetPose(statics_.back().get(), cell.T_cell_fixture * Eigen::Translation3d(0, -t.y(), 0));
    for (const auto& [name, mesh] : meshes) {
      parts_[name] = std::make_unique<fcl::CollisionObjectd>(Bvh(mesh));
    }
    // Self pairs: not adjacent along the chain (the gripper with the
    // flange's link and the one before it, as consecutive objects), not
    // already touching at home.
    Place(robot_.home());
    for (size_t a = 0; a < links_.size(); ++a) {
      for (size_t b = a + 2; b < links_.size(); ++b) {
        if (Touch(links_[a].obj.get(), links_[b].obj.get())) continue;
        self_.push_back({a, b});
      }
    }
  }

  // Parts not held at their poses of `tick`; `held` with the TCP.
  void SetMoment(const PartPoseAt& poses, int64_t tick,
                 const std::vector<std::pair<std::string, Eigen::Isometry3d>>& held) {
    held_.clear();
    free_parts_.clear();
    for (auto& [name, obj] : parts_) {
      bool is_held = false;
      for (const auto& h : held) {
        if (h.first != name) continue;
        is_held = true;
        held_.push_back({obj.get(), h.second});
      }
      if (is_held) continue;
      auto T = poses(name, tick);
      ASSERT_TRUE(T.ok()) << T.status().message();
      SetPose(obj.get(), cell_.T_cell_fixture * *T);
      free_parts_.push_back(obj.get());
    }
  }

  // What touches at q ("" when free).
  std::string Hit(const Eigen::VectorXd& q) {
    const auto poses = Place(q);
    const Eigen::Isometry3d tcp = robot_.Fk(q);
    std::vector<fcl::CollisionObjectd*> world;
    for (auto& s : statics_) world.push_back(s.get());
    world.insert(world.end(), free_parts_.begin(), free_parts_.end());
    for (size_t i = 0; i < links_.size(); ++i) {
      if (robot_.link_names()[links_[i].index] == "base_link") continue;  // on its stand
      for (auto* o : world) {
        if (Touch(links_[i].obj.get(), o)) {
          return robot_.link_names()[links_[i].index] + (i + 1 == links_.size() ? " gripper" : "") +
                 " vs scene object " + Name(o);
        }
      }
    }
    for (const auto& [a, b] : self_) {
      if (Touch(links_[a].obj.get(), links_[b].obj.get())) {
        return "self " + std::to_string(a) + "-" + std::to_string(b);
      }
    }
    for (auto& [obj, T_tcp_part] : held_) {
      SetPose(obj, tcp * T_tcp_part);
      for (auto* o : world) {
        if (Touch(obj, o)) return "held part vs scene object " + Name(o);
      }
      for (size_t i = 0; i + 2 < links_.size(); ++i) {  // not the flange's link nor the gripper
        if (Touch(obj, links_[i].obj.get())) return "held part vs link";
      }
    }
    return "";
  }

 private:
  std::string Name(const fcl::CollisionObjectd* o) const {
    for (const auto& [name, obj] : parts_) {
      if (obj.get() == o) return "part " + name;
    }
    for (size_t i = 0; i < statics_.size(); ++i) {
      if (statics_[i].get() == o) return i + 1 == statics_.size() ? "table" : "obstacle";
    }
    return "?";
  }
  struct Link {
    int index;
    Eigen::Isometry3d T_link_obj;
    Obj obj;
  };
  std::vector<Eigen::Isometry3d> Place(const Eigen::VectorXd& q) {
    const auto poses = robot_.LinkPoses(q);
    for (Link& l : links_) SetPose(l.obj.get(), poses[l.index] * l.T_link_obj);
    return poses;
  }
  const WorkcellModel& cell_;
  const RobotKinematics& robot_;
  std::vector<Link> links_;
  std::vector<std::pair<size_t, size_t>> self_;
  std::vector<Obj> statics_;
  std::map<std::string, Obj> parts_;
  std::vector<fcl::CollisionObjectd*> free_parts_;
  std::vector<std::pair<fcl::CollisionObjectd*, Eigen::Isometry3d>> held_;
};

class GrossCompile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    capture_ = new testing::ScriptedCapture(
        testing::Capture("airplane", {"bu_bl", "wt_bu", "c_wt", "bolt"}));
    auto cell = testing::Kr5Cell();
    ASSERT_TRUE(cell.ok()) << cell.status().ToString();
    cell_ = new WorkcellModel(std::move(*cell));
    auto p =
        CompileRobotProgram(capture_->plan, *cell_, capture_->PartPoses(), capture_->meshes, {});
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    program_ = new v1::RobotProgram(std::move(*p));
  }
  static void TearDownTestSuite() {
    delete capture_;
    delete cell_;
    delete program_;
  }

  // Checks every sample of every gross segment of `program` (from the
  // sample before the segment, its start) against `cell`; returns how many
  // segments were checked. `first_hit` gets the first collision of each
  // segment that has one, a line each.
  static int DenseCheck(const WorkcellModel& cell, const v1::RobotProgram& program,
                        std::string* first_hit) {
    IndependentCheck check(cell, capture_->meshes);
    const v1::RobotTrack& track = program.robots(0);
    const v1::AssemblyPlan& plan = capture_->plan;
    const auto poses = capture_->PartPoses();
    int segments = 0;
    for (const auto& seg : track.segments()) {
      if (seg.kind() != v1::SEGMENT_KIND_GROSS) continue;
      ++segments;
      // The moment: parts as stored when the demonstration's hand passed
      // the approach point (after the last step's departure for home); the
      // moving parts held between close and open.
      int64_t tick = plan.steps(plan.steps_size() - 1).depart_assembly().tick();
      std::vector<std::pair<std::string, Eigen::Isometry3d>> held;
      if (seg.step() >= 0) {
        const auto& step = plan.steps(seg.step());
        tick = seg.plan_step() == v1::PLAN_STEP_APPROACH_A ? step.approach_a().tick()
                                                           : step.approach_b().tick();
        if (seg.plan_step() == v1::PLAN_STEP_APPROACH_A_TO_B) {
          int64_t close = -1;
          for (const auto& in : track.instructions()) {
            if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE && in.step() == seg.step()) {
              close = in.sample();
            }
          }
          EXPECT_GE(close, 0);
          const Eigen::Isometry3d tcp = cell.robots[0].Fk(Q(track.samples(close)));
          std::vector<std::string> parts(step.moving_parts().begin(), step.moving_parts().end());
          if (parts.empty()) parts.push_back(step.moving_part());
          for (const auto& p : parts) {
            auto T = poses(p, step.grasp().tick());
            EXPECT_TRUE(T.ok());
            held.push_back({p, tcp.inverse() * cell.T_cell_fixture * *T});
          }
        }
      }
      check.SetMoment(poses, tick, held);
      for (int64_t k = std::max<int64_t>(0, seg.first_sample() - 1); k <= seg.last_sample(); ++k) {
        const std::string hit = check.Hit(Q(track.samples(k)));
        if (!hit.empty()) {  // the first of each segment
          *first_hit += "step " + std::to_string(seg.step()) + " sample " + std::to_string(k) +
                        " of [" + std::to_string(seg.first_sample()) + ", " +
                        std::to_string(seg.last_sample()) + "]: " + hit + "\n";
          break;
        }
      }
    }
    return segments;
  }

  static testing::ScriptedCapture* capture_;
  static WorkcellModel* cell_;
  static v1::RobotProgram* program_;
};
testing::ScriptedCapture* GrossCompile::capture_ = nullptr;
WorkcellModel* GrossCompile::cell_ = nullptr;
v1::RobotProgram* GrossCompile::program_ = nullptr;

Result<std::shared_ptr<const WorkcellModel>> ShippedCell(const std::string& name) {
  return LoadWorkcellFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/" + name);
}

TEST_F(GrossCompile, EveryGrossSegmentIsFreeAtEveryControlCycle) {
  std::string hit;
  const int segments = DenseCheck(*cell_, *program_, &hit);
  // Per step onto the grasp's approach and onto the mate's, then home.
  EXPECT_EQ(segments, 2 * capture_->plan.steps_size() + 1);
  EXPECT_TRUE(hit.empty()) << hit;
  for (const auto& seg : program_->robots(0).segments()) {
    if (seg.kind() != v1::SEGMENT_KIND_GROSS) continue;
    EXPECT_TRUE(seg.collision_checked());
    EXPECT_NE(seg.note().find("parts at tick"), std::string::npos) << seg.note();
    std::cout << "step " << seg.step() << " " << v1::PlanStep_Name(seg.plan_step()) << ": "
              << seg.note() << "\n";
  }
  // The check does see collisions: a box on the TCP of a gross sample.
  WorkcellModel probe = *cell_;
  const auto& track = program_->robots(0);
  int64_t mid = -1;
  for (const auto& seg : track.segments()) {
    if (seg.kind() == v1::SEGMENT_KIND_GROSS && seg.step() == 1) {
      mid = (seg.first_sample() + seg.last_sample()) / 2;
      break;
    }
  }
  ASSERT_GE(mid, 0);
  const Eigen::Isometry3d tcp = cell_->robots[0].Fk(Q(track.samples(mid)));
  auto* o = probe.spec.add_obstacles();
  o->set_name("probe");
  *o->mutable_pose() = core::ToProtoPose(
      Eigen::Isometry3d(Eigen::Translation3d(tcp * Eigen::Vector3d(0, 0, -0.085))));
  o->mutable_box_half_extents_m()->set_x(0.01);
  o->mutable_box_half_extents_m()->set_y(0.01);
  o->mutable_box_half_extents_m()->set_z(0.01);
  std::string probe_hit;
  DenseCheck(probe, *program_, &probe_hit);
  EXPECT_NE(probe_hit.find("step 1"), std::string::npos) << probe_hit;
}

TEST_F(GrossCompile, GrossSamplesKeepJointLimitsAndJoinTheFineMotionAtRest) {
  const RobotKinematics& r = cell_->robots[0];
  const auto& track = program_->robots(0);
  const double dt = program_->control_cycle_s();
  // The timing (gross_motion.h): half the URDF speed, reached in 0.25 s.
  const GrossMotionSettings gs;
  int checked = 0;
  for (const auto& seg : track.segments()) {
    if (seg.kind() != v1::SEGMENT_KIND_GROSS || seg.last_sample() <= seg.first_sample()) continue;
    for (int64_t k = std::max<int64_t>(1, seg.first_sample()); k <= seg.last_sample(); ++k) {
      const Eigen::VectorXd q = Q(track.samples(k)), q_prev = Q(track.samples(k - 1));
      for (int j = 0; j < r.dof(); ++j) {
        const JointLimit& l = r.limits()[j];
        const double v_max = gs.joint_speed_fraction * l.velocity;
        const double a_max = v_max / gs.joint_accel_time_s;
        ASSERT_GE(q[j], l.lower) << l.joint << " sample " << k;
        ASSERT_LE(q[j], l.upper) << l.joint << " sample " << k;
        ASSERT_LE(std::abs(track.samples(k).velocity(j)), v_max * (1 + 1e-9))
            << l.joint << " sample " << k;
        ASSERT_LE(std::abs(q[j] - q_prev[j]) / dt, v_max * (1 + 1e-9)) << l.joint << " " << k;
        if (k >= std::max<int64_t>(2, seg.first_sample() + 1)) {
          const double acc =
              std::abs(q[j] - 2 * q_prev[j] + Q(track.samples(k - 2))[j]) / (dt * dt);
          ASSERT_LE(acc, a_max * (1 + 1e-6) + 1e-9) << l.joint << " sample " << k;
        }
      }
      ++checked;
    }
    // At rest where it joins the fine motion: the first and last steps are
    // the trapezoid's slowest (at most one cycle of acceleration).
    for (int j = 0; j < r.dof(); ++j) {
      const double a_max = gs.joint_speed_fraction * r.limits()[j].velocity / gs.joint_accel_time_s;
      EXPECT_LE(std::abs(track.samples(seg.first_sample()).velocity(j)), a_max * dt + 1e-9);
      EXPECT_LE(std::abs(track.samples(seg.last_sample()).velocity(j)), a_max * dt + 1e-9);
    }
  }
  EXPECT_GT(checked, 500);
}

TEST_F(GrossCompile, GoalInCollisionNamesTheStepAndWhatTouches) {
  // A small box where the gripper body is at step 0's approach point.
  const auto& step = capture_->plan.steps(0);
  auto g = GraspToGripper(step.grasp(), cell_->spec.robots(0).gripper(), 0);
  ASSERT_TRUE(g.ok());
  auto T_ref =
      capture_->PartPoses()(step.approach_a().reference_part(), step.approach_a().reference_tick());
  ASSERT_TRUE(T_ref.ok());
  const Eigen::Isometry3d tcp = cell_->T_cell_fixture * *T_ref *
                                FromTransform4x4(step.approach_a().t_part_palm()) * g->T_palm_tcp;
  WorkcellModel cell = *cell_;
  auto* o = cell.spec.add_obstacles();
  o->set_name("probe");
  *o->mutable_pose() = core::ToProtoPose(
      Eigen::Isometry3d(Eigen::Translation3d(tcp * Eigen::Vector3d(0, 0, -0.085))));
  o->mutable_box_half_extents_m()->set_x(0.01);
  o->mutable_box_half_extents_m()->set_y(0.01);
  o->mutable_box_half_extents_m()->set_z(0.01);
  auto p = CompileRobotProgram(capture_->plan, cell, capture_->PartPoses(), capture_->meshes, {});
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Code::kFailedPrecondition);
  const std::string& msg = p.status().message();
  EXPECT_NE(msg.find("step 0 (mate " + step.mate() +
                     ") PLAN_STEP_APPROACH_A: gross motion: "
                     "goal in collision: "),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("touches obstacle \"probe\""), std::string::npos) << msg;
}

TEST_F(GrossCompile, NoPathWithinTheBudgetNamesTheStepAndTheBudget) {
  // A budget spent before the search starts: the error's form. (A goal that
  // no search reaches, walled off: GrossPlannerTest.WalledOffGoal...)
  GrossCompileOptions gross;
  gross.time_budget_s = 1e-9;
  gross.roadmap_milestones = 0;
  auto p = CompileRobotProgram(capture_->plan, *cell_, capture_->PartPoses(), capture_->meshes, {},
                               gross);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Code::kFailedPrecondition);
  EXPECT_NE(p.status().message().find("step 0 (mate bu_bl) PLAN_STEP_APPROACH_A: gross motion: no "
                                      "collision-free path found within the budget of 0.000000 s"),
            std::string::npos)
      << p.status().message();
}

TEST_F(GrossCompile, WithoutAPartsMeshTheCompileRefuses) {
  PartMeshes some = capture_->meshes;
  some.erase(capture_->plan.steps(0).moving_part());
  auto p = CompileRobotProgram(capture_->plan, *cell_, capture_->PartPoses(), some, {});
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Code::kInvalidArgument);
  EXPECT_NE(p.status().message().find("no mesh for part " + capture_->plan.steps(0).moving_part()),
            std::string::npos)
      << p.status().message();
}

// Change the workcell, rerun (issue 13 item 6): the same capture compiles
// for kr5-obstacle, whose wall stands on kr5-cell's gross path; the new
// path goes round it, checked densely against the variant.
TEST_F(GrossCompile, VariantWithAWallCompilesAroundIt) {
  auto variant = ShippedCell("kr5-obstacle");
  ASSERT_TRUE(variant.ok()) << variant.status().ToString();
  ASSERT_EQ((*variant)->spec.obstacles_size(), 1);
  std::string hit;
  DenseCheck(**variant, *program_, &hit);
  EXPECT_FALSE(hit.empty()) << "kr5-cell's gross path misses the variant's wall";
  std::cout << "kr5-cell's program in kr5-obstacle: " << hit << "\n";

  auto p =
      CompileRobotProgram(capture_->plan, **variant, capture_->PartPoses(), capture_->meshes, {});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  std::string variant_hit;
  EXPECT_EQ(DenseCheck(**variant, *p, &variant_hit), 2 * capture_->plan.steps_size() + 1);
  EXPECT_TRUE(variant_hit.empty()) << variant_hit;
  // The gross segments differ; the fine ones are the same motions.
  int differ = 0;
  const auto& a = program_->robots(0);
  const auto& b = p->robots(0);
  ASSERT_EQ(a.segments_size(), b.segments_size());
  for (int i = 0; i < a.segments_size(); ++i) {
    const auto& sa = a.segments(i);
    const auto& sb = b.segments(i);
    ASSERT_EQ(sa.kind(), sb.kind());
    if (sa.kind() != v1::SEGMENT_KIND_GROSS) continue;
    const int64_t na = sa.last_sample() - sa.first_sample(),
                  nb = sb.last_sample() - sb.first_sample();
    bool same = na == nb;
    for (int64_t k = 0; same && k <= na; ++k) {
      same =
          (Q(a.samples(sa.first_sample() + k)) - Q(b.samples(sb.first_sample() + k))).norm() < 1e-9;
    }
    if (!same) {
      ++differ;
      std::cout << "step " << sa.step() << " " << v1::PlanStep_Name(sa.plan_step()) << ": " << na
                << " -> " << nb << " cycles; " << sb.note() << "\n";
    }
  }
  EXPECT_GE(differ, 1);
  EXPECT_LT(p->tracking().max_position_error_m(), 1e-4);
}

// An obstacle over the whole fixture: the compile fails, naming the step
// and what the robot would touch there.
TEST_F(GrossCompile, FixtureCoveredEntirelyFailsNamingTheStepAndCause) {
  const auto& step = capture_->plan.steps(0);
  auto T_a = capture_->PartPoses()(step.part_a(), step.approach_b().tick());
  ASSERT_TRUE(T_a.ok());
  const Eigen::Vector3d c = cell_->T_cell_fixture * T_a->translation();
  WorkcellModel cell = *cell_;
  auto* o = cell.spec.add_obstacles();
  o->set_name("cover");
  *o->mutable_pose() =
      core::ToProtoPose(Eigen::Isometry3d(Eigen::Translation3d(c + Eigen::Vector3d(0, 0.1, 0))));
  o->mutable_box_half_extents_m()->set_x(0.1);
  o->mutable_box_half_extents_m()->set_y(0.1);
  o->mutable_box_half_extents_m()->set_z(0.1);
  auto p = CompileRobotProgram(capture_->plan, cell, capture_->PartPoses(), capture_->meshes, {});
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Code::kFailedPrecondition);
  const std::string& msg = p.status().message();
  std::cout << msg << "\n";
  // The cover (20 cm about the approach point) reaches the carried part's
  // start as well as its goal in some captures: either end names it.
  const std::string at =
      "step 0 (mate " + step.mate() + ") PLAN_STEP_APPROACH_A_TO_B: gross motion: ";
  EXPECT_TRUE(msg.find(at + "goal in collision: ") != std::string::npos ||
              msg.find(at + "start in collision: ") != std::string::npos)
      << msg;
  EXPECT_NE(msg.find("touches obstacle \"cover\""), std::string::npos) << msg;
}

// Two robots (issue 13 item 3): kr5-dual, and the airplane's plan with the
// wing's step done by the left hand. The scripted capture has one (right)
// hand; the synthetic demonstrator with --hands both (a real-time run
// through a server) takes parts lying at x < 0 with the left hand, and of
// the airplane's moved parts only the wing lies there: the same split here,
// in-process and deterministic.
std::vector<std::unique_ptr<fcl::CollisionObjectd>> RobotObjects(
    const WorkcellModel& cell, int r, std::vector<int>* index, std::vector<Eigen::Isometry3d>* T) {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> out;
  const RobotKinematics& k = cell.robots[r];
  for (const LinkMesh& lm : k.link_meshes()) {
    int i = 0;
    while (k.link_names()[i] != lm.link) ++i;
    out.push_back(std::make_unique<fcl::CollisionObjectd>(Bvh(lm.mesh)));
    index->push_back(i);
    T->push_back(Eigen::Isometry3d::Identity());
  }
  const auto& g = cell.spec.robots(r).gripper();
  const double depth = k.T_flange_tcp().translation().norm() - g.finger_length_m();
  Eigen::Isometry3d Tg = Eigen::Isometry3d::Identity();
  Tg.linear() = k.T_flange_tcp().linear();
  Tg.translate(Eigen::Vector3d(0, 0, 0.5 * depth));
  out.push_back(std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(
      2 * std::max(g.finger_width_m(), 0.01), g.stroke_m() + 2 * g.finger_width_m(), depth)));
  index->push_back(static_cast<int>(k.link_names().size()) - 1);
  T->push_back(Tg);
  return out;
}

TEST(GrossCompileDual, TwoRobotsTakeTurnsWithSyncPointsAndNeverTouch) {
  auto capture = testing::Capture("airplane", {"bu_bl", "wt_bu", "c_wt", "bolt"});
  ASSERT_EQ(capture.plan.steps_size(), 4);
  for (auto& step : *capture.plan.mutable_steps()) {
    step.set_hand(step.moving_part() == "wing_top" ? v1::HAND_SIDE_LEFT : v1::HAND_SIDE_RIGHT);
  }
  auto cell = ShippedCell("kr5-dual");
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  ASSERT_EQ((*cell)->robots.size(), 2u);
  auto p = CompileRobotProgram(capture.plan, **cell, capture.PartPoses(), capture.meshes, {});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_EQ(p->robots_size(), 2);
  const auto& left = p->robots(0);
  const auto& right = p->robots(1);
  EXPECT_EQ(left.robot(), "kr5-left");
  ASSERT_EQ(left.samples_size(), right.samples_size());
  // Steps go to the robot of their hand: closes by step.
  auto closes = [](const v1::RobotTrack& t) {
    std::vector<int> s;
    for (const auto& in : t.instructions()) {
      if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE) s.push_back(in.step());
    }
    return s;
  };
  EXPECT_EQ(closes(left), std::vector<int>({1}));
  EXPECT_EQ(closes(right), std::vector<int>({0, 2, 3}));
  // Sync points: the same ids at the same samples on both tracks, one per
  // change of robot (0 -> 1 -> 2: two).
  auto syncs = [](const v1::RobotTrack& t) {
    std::vector<std::pair<int, int64_t>> s;
    for (const auto& in : t.instructions()) {
      if (in.kind() == v1::INSTRUCTION_KIND_SYNC) s.push_back({in.sync_id(), in.sample()});
    }
    return s;
  };
  EXPECT_EQ(syncs(left).size(), 2u);
  EXPECT_EQ(syncs(left), syncs(right));
  // Between two sync points only one robot moves.
  for (int64_t k = 1; k < left.samples_size(); ++k) {
    const bool l = (Q(left.samples(k)) - Q(left.samples(k - 1))).norm() > 0;
    const bool r = (Q(right.samples(k)) - Q(right.samples(k - 1))).norm() > 0;
    ASSERT_FALSE(l && r) << "both move at sample " << k;
  }
  // Every gross segment checked; at every control cycle of the whole
  // program the two robots' links and gripper bodies are apart (own FCL).
  for (const v1::RobotTrack* t : {&left, &right}) {
    for (const auto& seg : t->segments()) {
      if (seg.kind() == v1::SEGMENT_KIND_GROSS) {
        EXPECT_TRUE(seg.collision_checked());
      }
    }
  }
  std::vector<int> ia, ib;
  std::vector<Eigen::Isometry3d> Ta, Tb;
  auto a = RobotObjects(**cell, 0, &ia, &Ta);
  auto b = RobotObjects(**cell, 1, &ib, &Tb);
  for (int64_t k = 0; k < left.samples_size(); ++k) {
    const auto pa = (*cell)->robots[0].LinkPoses(Q(left.samples(k)));
    const auto pb = (*cell)->robots[1].LinkPoses(Q(right.samples(k)));
    for (size_t i = 0; i < a.size(); ++i) SetPose(a[i].get(), pa[ia[i]] * Ta[i]);
    for (size_t i = 0; i < b.size(); ++i) SetPose(b[i].get(), pb[ib[i]] * Tb[i]);
    for (size_t i = 0; i < a.size(); ++i) {
      for (size_t j = 0; j < b.size(); ++j) {
        ASSERT_FALSE(Touch(a[i].get(), b[j].get()))
            << "sample " << k << " objects " << i << ", " << j;
      }
    }
  }
  for (const auto& seg : left.segments()) {
    if (seg.kind() == v1::SEGMENT_KIND_GROSS) std::cout << "left: " << seg.note() << "\n";
  }
}

}  // namespace
}  // namespace democap::robot
