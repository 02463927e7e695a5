// Robot–robot contact detected by the run's engine (issue 13; docs/robot-run.md
// "Two robots"): hand-made two-track programs for kr5-dual executed in the
// run's physics scene by the run's own scene and observer (RunScene,
// RunObserver, as WorkcellService.RunRobotProgram uses them), the airplane's
// parts on the table. kr5-left swinging its shoulder into kr5-right is
// reported as collisions naming both robots and their links, first at the
// tick the test's own FCL check (tests/robot/robot_bodies.h) finds the first
// sample touching, with the same pairs of links; swinging the other way, or
// both at home, reports none. The check runs at every control cycle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "server/geometry/point_collider_cache.h"
#include "server/robot/workcell_loader.h"
#include "server/rpc/robot_run_internal.h"
#include "server/scene/assembly_loader.h"
#include "tests/robot/robot_bodies.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;
using Pairs = std::set<std::pair<std::string, std::string>>;

constexpr int kSamples = 500;  // a swing: 2 s at the 4 ms cycle

class RobotContact : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto cell =
        robot::LoadWorkcellFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-dual");
    ASSERT_TRUE(cell.ok()) << cell.status().ToString();
    cell_ = new std::shared_ptr<const robot::WorkcellModel>(*cell);
    auto airplane =
        scene::LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/airplane",
                                  std::make_shared<geometry::PointColliderCache>());
    ASSERT_TRUE(airplane.ok()) << airplane.status().ToString();
    airplane_ = new std::shared_ptr<scene::PhysicsAssemblyModel>(*airplane);
  }
  static void TearDownTestSuite() {
    delete cell_;
    delete airplane_;
  }
  void SetUp() override { ASSERT_TRUE(cell_ && airplane_); }

  static const robot::WorkcellModel& cell() { return **cell_; }

  // kr5-left's home with its first joint (the shoulder's yaw) turned by
  // `angle` rad at sample k of n (a smoothstep from home), kr5-right at home.
  static Eigen::VectorXd LeftAt(double angle, int k, int n) {
    const double s = static_cast<double>(k) / (n - 1);
    Eigen::VectorXd q = cell().robots[0].home();
    q[0] += angle * s * s * (3 - 2 * s);
    return q;
  }

  // The two-track program: kr5-left swings by `angle` over n samples,
  // kr5-right holds its home; one unchecked GROSS segment outside steps each.
  static v1::RobotProgram Swing(double angle, int n) {
    v1::RobotProgram p;
    p.set_assembly("airplane");
    p.set_workcell("kr5-dual");
    p.set_control_cycle_s(cell().spec.control_cycle_s());
    p.set_duration_s((n - 1) * p.control_cycle_s());
    for (int r = 0; r < 2; ++r) {
      const robot::RobotKinematics& k = cell().robots[static_cast<size_t>(r)];
      v1::RobotTrack* t = p.add_robots();
      t->set_robot(cell().spec.robots(r).name());
      for (const auto& j : k.joint_names()) t->add_joint_names(j);
      for (int i = 0; i < n; ++i) {
        const Eigen::VectorXd q = r == 0 ? LeftAt(angle, i, n) : k.home();
        v1::TrajectorySample* s = t->add_samples();
        s->set_t_s(i * p.control_cycle_s());
        for (int j = 0; j < q.size(); ++j) {
          s->add_position(q[j]);
          s->add_velocity(0);
        }
      }
      v1::ProgramSegment* seg = t->add_segments();
      seg->set_kind(v1::SEGMENT_KIND_GROSS);
      seg->set_step(-1);
      seg->set_first_sample(0);
      seg->set_last_sample(n - 1);
      seg->set_note("hand-made: robot-robot contact test");
    }
    return p;
  }

  // The test's own check: the touching (kr5-left body, kr5-right body)
  // pairs at sample k of Swing(angle, kSamples).
  static Pairs TouchingAt(double angle, int k) {
    static TestRobotBodies* a = new TestRobotBodies(MakeTestRobotBodies(cell(), 0));
    static TestRobotBodies* b = new TestRobotBodies(MakeTestRobotBodies(cell(), 1));
    a->Place(cell().robots[0].LinkPoses(LeftAt(angle, k, kSamples)));
    b->Place(cell().robots[1].LinkPoses(cell().robots[1].home()));
    return TouchingBodies(*a, *b);
  }

  // The program run as RunRobotProgram runs it (no plan steps): the report.
  static v1::RobotRunReport Run(const v1::RobotProgram& program) {
    v1::AssemblyPlan plan;
    auto run = rpc::MakeRunModel(**airplane_, cell(), program, plan, {}, scene::PhysicsOptions{});
    EXPECT_TRUE(run.ok()) << run.status().ToString();
    if (!run.ok()) return {};
    rpc::RunObserver observer(**run, plan);
    rpc::RunScene scene(**run, &observer);
    for (int64_t tick = 0; tick < 2000; ++tick) {
      v1::Frame frame;
      frame.set_tick(tick);
      scene.Step({}, &frame);
      if (observer.done() && tick >= observer.done_at() + 2) break;
    }
    EXPECT_TRUE(observer.done());
    return observer.Report();
  }

  // The robot–robot collisions of `report`.
  static std::vector<v1::RunCollision> RobotHits(const v1::RobotRunReport& report) {
    std::vector<v1::RunCollision> out;
    for (const auto& c : report.collisions())
      if (!c.other_robot().empty()) out.push_back(c);
    return out;
  }

  static std::shared_ptr<const robot::WorkcellModel>* cell_;
  static std::shared_ptr<scene::PhysicsAssemblyModel>* airplane_;
};

std::shared_ptr<const robot::WorkcellModel>* RobotContact::cell_ = nullptr;
std::shared_ptr<scene::PhysicsAssemblyModel>* RobotContact::airplane_ = nullptr;

// kr5-left's shoulder yaw swung by ±a from home, a as far as both joint
// limits allow (1e-3 rad inside; 80 deg for kr5-dual's home): the swing
// toward kr5-right and the one away from it, which the test's own check
// tells apart (a touch along one, none along the other).
struct Swings {
  double into = 0, away = 0;
  int first = -1;  // the first sample of Swing(into) touching
};

Swings FindSwings(const robot::WorkcellModel& cell,
                  const std::function<Pairs(double, int)>& touching) {
  const robot::JointLimit& yaw = cell.robots[0].limits()[0];
  const double home = cell.robots[0].home()[0];
  const double a = std::min(yaw.upper - home, home - yaw.lower) - 1e-3;
  Swings s;
  for (double angle : {a, -a}) {
    int first = -1;
    for (int k = 0; k < kSamples && first < 0; ++k)
      if (!touching(angle, k).empty()) first = k;
    if (first >= 0 && s.first < 0) {
      s.into = angle;
      s.first = first;
      s.away = -angle;
    }
  }
  return s;
}

// The tick whose control cycles reach sample k (tick t runs samples
// 5t + 1 .. 5t + 5 when no robot waits).
int64_t TickOf(int k) { return (k - 1) / 5; }

TEST_F(RobotContact, ArmSwungIntoTheOtherRobotIsReportedWithBothLinksAtTheFirstTouch) {
  const Swings s = FindSwings(cell(), TouchingAt);
  ASSERT_GE(s.first, 1) << "no yaw of kr5-left within its limits reaches kr5-right";
  for (int k = 0; k < kSamples; ++k)
    ASSERT_TRUE(TouchingAt(s.away, k).empty()) << "the swing away touches at sample " << k;

  const v1::RobotRunReport report = Run(Swing(s.into, kSamples));
  const std::vector<v1::RunCollision> hits = RobotHits(report);
  ASSERT_FALSE(hits.empty()) << "the run's engine found no robot-robot contact";
  // The first episode starts at the tick of the first touching sample, with
  // exactly the pairs the test's check finds in that tick's cycles.
  const int64_t tick = TickOf(s.first);
  Pairs expected, reported;
  for (int k = static_cast<int>(5 * tick + 1); k <= 5 * tick + 5; ++k)
    for (const auto& p : TouchingAt(s.into, k)) expected.insert(p);
  for (const auto& c : hits) {
    EXPECT_GE(c.tick(), tick) << c.link() << " / " << c.other_link();
    EXPECT_EQ(c.robot(), "kr5-left");
    EXPECT_EQ(c.other_robot(), "kr5-right");
    EXPECT_TRUE(c.part().empty());
    EXPECT_EQ(c.step(), -1);
    EXPECT_EQ(c.segment(), v1::SEGMENT_KIND_GROSS);
    EXPECT_FALSE(c.collision_checked());
    EXPECT_GE(c.depth_m(), 0);
    if (c.tick() == tick) reported.insert({c.link(), c.other_link()});
  }
  EXPECT_EQ(hits.front().tick(), tick);
  EXPECT_EQ(reported, expected);
  // Every pair the test's check finds anywhere in the swing is reported.
  Pairs all_expected, all_reported;
  for (int k = 0; k < kSamples; ++k)
    for (const auto& p : TouchingAt(s.into, k)) all_expected.insert(p);
  for (const auto& c : hits) all_reported.insert({c.link(), c.other_link()});
  EXPECT_EQ(all_reported, all_expected);
  EXPECT_FALSE(report.all_assembled());
  EXPECT_EQ(report.robot_contact_cycles(), report.ticks() * 5);
  std::printf(
      "kr5-left yaw %+.1f deg: first touch at sample %d (tick %lld): %zu robot-robot "
      "collisions, the first %s / %s, depth %.2f mm\n",
      s.into * 180 / M_PI, s.first, static_cast<long long>(tick), hits.size(),
      hits.front().link().c_str(), hits.front().other_link().c_str(),
      hits.front().depth_m() * 1000);
}

TEST_F(RobotContact, ArmSwungAwayOrBothAtHomeReportNoRobotContact) {
  const Swings s = FindSwings(cell(), TouchingAt);
  ASSERT_GE(s.first, 1);
  for (double angle : {s.away, 0.0}) {
    const v1::RobotRunReport report = Run(Swing(angle, kSamples));
    EXPECT_TRUE(RobotHits(report).empty()) << "yaw " << angle;
    EXPECT_GT(report.ticks(), kSamples / 5);
    EXPECT_EQ(report.robot_contact_cycles(), report.ticks() * 5);
  }
}

}  // namespace
}  // namespace democap::e2e
