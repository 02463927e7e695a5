// The robot preview's timeline: a program's segments placed at the ticks of
// a run whose frames name the program sample each robot was at.
#include <gtest/gtest.h>

#include "clients/web/robot_timeline.h"

namespace democap::web::internal {
namespace {

namespace v1 = democap::v1;

v1::RobotProgram TwoRobotProgram() {
  v1::RobotProgram p;
  p.set_control_cycle_s(0.004);
  p.set_duration_s(0.4);
  for (const char* name : {"left", "right"}) {
    auto* t = p.add_robots();
    t->set_robot(name);
    t->add_joint_names("a1");
    for (int i = 0; i < 100; ++i) t->add_samples()->add_position(i);
    auto seg = [t](v1::SegmentKind kind, int step, int64_t a, int64_t b) {
      auto* s = t->add_segments();
      s->set_kind(kind);
      s->set_step(step);
      s->set_first_sample(a);
      s->set_last_sample(b);
      s->set_collision_checked(kind == v1::SEGMENT_KIND_GROSS);
    };
    seg(v1::SEGMENT_KIND_GROSS, -1, 0, 29);
    seg(v1::SEGMENT_KIND_WAIT, 0, 30, 30);
    seg(v1::SEGMENT_KIND_APPROACH, 0, 31, 59);
    seg(v1::SEGMENT_KIND_FINE, 0, 60, 99);
  }
  return p;
}

// Frames at 5 samples a tick; the right robot holds sample 30 (a sync wait)
// for ticks 6..9, then goes on 4 ticks behind; the run stops at tick 15.
SampleTicks TwoRobotRun() {
  SampleTicks ticks;
  for (int tick = 0; tick <= 15; ++tick) {
    v1::Frame f;
    f.set_tick(tick);
    auto* l = f.add_robots();
    l->set_robot("left");
    l->set_program_sample(std::min(99, tick * 5));
    auto* r = f.add_robots();
    r->set_robot("right");
    r->set_program_sample(tick < 6 ? tick * 5 : tick < 10 ? 30 : 30 + (tick - 9) * 5);
    ticks.Add(f);
  }
  return ticks;
}

TEST(RobotTimeline, SegmentsAtTheTicksTheirSamplesRan) {
  const auto j = ProgramTimeline(TwoRobotProgram(), TwoRobotRun());
  EXPECT_EQ(j["control_cycle_s"].get<double>(), 0.004);
  ASSERT_EQ(j["robots"].size(), 2u);
  const auto& left = j["robots"][0]["segments"];
  EXPECT_EQ(j["robots"][0]["robot"], "left");
  EXPECT_EQ(left[0]["kind"], "gross");
  EXPECT_EQ(left[0]["first_tick"], 0);
  EXPECT_EQ(left[0]["last_tick"], 5);  // samples 0..25; tick 6 is sample 30
  EXPECT_EQ(left[1]["kind"], "wait");
  EXPECT_EQ(left[1]["first_tick"], 6);
  EXPECT_EQ(left[1]["last_tick"], 6);
  EXPECT_EQ(left[2]["kind"], "approach");
  EXPECT_EQ(left[2]["first_tick"], 7);
  EXPECT_EQ(left[2]["last_tick"], 11);
  EXPECT_EQ(left[3]["kind"], "fine");
  EXPECT_EQ(left[3]["first_tick"], 12);
  EXPECT_EQ(left[3]["last_tick"], 15);
  EXPECT_EQ(left[3]["step"], 0);
  EXPECT_EQ(left[0]["step"], -1);
  EXPECT_TRUE(left[0]["collision_checked"].get<bool>());
}

TEST(RobotTimeline, AWaitSpansTheTicksHeldAndUnreachedSegmentsHaveNoTicks) {
  const auto j = ProgramTimeline(TwoRobotProgram(), TwoRobotRun());
  const auto& right = j["robots"][1]["segments"];
  EXPECT_EQ(right[1]["kind"], "wait");
  EXPECT_EQ(right[1]["first_tick"], 6);
  EXPECT_EQ(right[1]["last_tick"], 9);
  EXPECT_EQ(right[2]["first_tick"], 10);  // sample 35
  EXPECT_EQ(right[2]["last_tick"], 14);   // sample 55
  // Sample 60 is reached at tick 15, 99 never: the fine segment starts, ends open.
  EXPECT_EQ(right[3]["first_tick"], 15);
  EXPECT_EQ(right[3]["last_tick"], 15);
  const auto none = TwoRobotRun().TicksOf("right", 200, 300);
  EXPECT_EQ(none.first, -1);
  EXPECT_EQ(none.second, -1);
  EXPECT_EQ(TwoRobotRun().TicksOf("nobody", 0, 99).first, -1);
}

}  // namespace
}  // namespace democap::web::internal
