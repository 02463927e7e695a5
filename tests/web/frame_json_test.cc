// The compact frame JSON the page reads: doubles survive exactly, the 25
// joints per hand are in chain order, enums are short names.
#include <gtest/gtest.h>

#include <cmath>

#include "clients/web/frame_json.h"

namespace democap::web {
namespace {

democap::v1::Frame SampleFrame() {
  democap::v1::Frame f;
  f.set_tick(241);
  f.set_time_us(4'820'000);
  auto* p = f.add_parts();
  p->set_instance("wing_top");
  p->mutable_pose()->mutable_position_m()->set_x(0.1 + 0.2);  // 0.30000000000000004
  p->mutable_pose()->mutable_position_m()->set_y(-1.0 / 3.0);
  p->mutable_pose()->mutable_position_m()->set_z(5e-324);  // smallest subnormal
  p->mutable_pose()->mutable_orientation()->set_w(std::sqrt(0.5));
  p->mutable_pose()->mutable_orientation()->set_y(std::sqrt(0.5));
  p->set_grasped_by(democap::v1::GRASP_HOLDER_LEFT);
  p->set_body("body_lower");
  auto* h = f.add_hands();
  h->mutable_hand()->set_side(democap::v1::HAND_SIDE_RIGHT);
  for (int d = 0; d < 5; ++d) {
    auto* digit = h->mutable_hand()->add_digits();
    for (int b = 0; b < 4; ++b) {
      auto* bone = digit->add_bones();
      bone->mutable_prev_joint_m()->set_x(d * 10 + b);
      bone->mutable_next_joint_m()->set_x(d * 10 + b + 1);
      bone->set_width_m(0.01 + d * 0.001);
    }
  }
  auto* c = h->add_contacts();
  c->set_finger(democap::v1::FINGER_THUMB);
  c->add_parts("wing_top");
  auto* a = f.add_arrows();
  a->set_from_instance("wing_top");
  a->set_to_instance("cockpit");
  a->mutable_color()->set_r(117);
  a->mutable_color()->set_g(62);
  a->mutable_color()->set_b(148);
  a->mutable_color()->set_alpha(0.5);
  auto* e = f.add_events();
  e->set_tick(241);
  e->set_kind(democap::v1::EVENT_KIND_GRASP);
  e->set_hand(democap::v1::HAND_SIDE_LEFT);
  e->set_part("wing_top");
  return f;
}

TEST(FrameJson, DoublesRoundTripExactlyThroughText) {
  const auto f = SampleFrame();
  const auto j = nlohmann::json::parse(FrameToJson(f).dump());
  const auto& pos = f.parts(0).pose().position_m();
  EXPECT_EQ(j["parts"][0]["p"][0].get<double>(), pos.x());
  EXPECT_EQ(j["parts"][0]["p"][1].get<double>(), pos.y());
  EXPECT_EQ(j["parts"][0]["p"][2].get<double>(), pos.z());
  EXPECT_EQ(j["parts"][0]["q"][0].get<double>(), std::sqrt(0.5));
  EXPECT_EQ(j["parts"][0]["q"][2].get<double>(), std::sqrt(0.5));
}

TEST(FrameJson, PartsEventsArrowsUseShortNames) {
  const auto j = FrameToJson(SampleFrame());
  EXPECT_EQ(j["tick"], 241);
  EXPECT_EQ(j["parts"][0]["name"], "wing_top");
  EXPECT_EQ(j["parts"][0]["grasped"], "left");
  EXPECT_EQ(j["parts"][0]["body"], "body_lower");
  EXPECT_EQ(j["events"][0]["kind"], "grasp");
  EXPECT_EQ(j["events"][0]["hand"], "left");
  EXPECT_FALSE(j["events"][0].contains("other_part"));
  EXPECT_EQ(j["arrows"][0]["rgba"], nlohmann::json::parse("[117, 62, 148, 0.5]"));
  EXPECT_FALSE(j.contains("tutorial"));
}

TEST(FrameJson, HandJointsFollowEachDigitsChain) {
  const auto j = FrameToJson(SampleFrame());
  const auto& hand = j["hands"][0];
  EXPECT_EQ(hand["side"], "right");
  ASSERT_EQ(hand["joints"].size(), 75u);  // 5 digits x 5 joints x 3
  for (int d = 0; d < 5; ++d)
    for (int k = 0; k < 5; ++k)
      EXPECT_EQ(hand["joints"][(d * 5 + k) * 3].get<double>(), d * 10 + k);
  EXPECT_EQ(hand["widths"].size(), 5u);
  EXPECT_EQ(hand["contacts"]["thumb"], nlohmann::json::parse(R"(["wing_top"])"));
}

TEST(FrameJson, TutorialOnlyWhenSet) {
  auto f = SampleFrame();
  f.mutable_tutorial()->set_part_a("body_lower");
  f.mutable_tutorial()->set_part_b("body_upper");
  f.mutable_tutorial()->set_media("tutorials/airplane_bu_bl.mp4");
  const auto j = FrameToJson(f);
  EXPECT_EQ(j["tutorial"]["media"], "tutorials/airplane_bu_bl.mp4");
}

TEST(FrameJson, RobotJointsExactAndOnlyInRobotRuns) {
  auto f = SampleFrame();
  EXPECT_FALSE(FrameToJson(f).contains("robots"));
  auto* r = f.add_robots();
  r->set_robot("kr5");
  for (double q : {1.5708, -0.2, 0.1 + 0.2, 0.0, 1.0 / 3.0, -3.0}) r->add_position(q);
  r->set_program_sample(1250);
  r->set_gripper_width_m(0.042);
  const auto j = nlohmann::json::parse(FrameToJson(f).dump());
  ASSERT_EQ(j["robots"].size(), 1u);
  EXPECT_EQ(j["robots"][0]["robot"], "kr5");
  ASSERT_EQ(j["robots"][0]["q"].size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(j["robots"][0]["q"][i].get<double>(), r->position(i));
  EXPECT_EQ(j["robots"][0]["sample"], 1250);
  EXPECT_EQ(j["robots"][0]["gripper_m"].get<double>(), 0.042);
}

TEST(FrameJson, UpdateCarriesDropCountsAndStatus) {
  democap::v1::SceneUpdate u;
  *u.mutable_frame() = SampleFrame();
  u.set_dropped_total(7);
  u.set_dropped_since_last(2);
  u.set_session_status(democap::v1::SESSION_STATUS_ENDED);
  const auto j = UpdateToJson(u, 3);
  EXPECT_EQ(j["type"], "update");
  EXPECT_EQ(j["dropped_total"], 7);
  EXPECT_EQ(j["dropped_since_last"], 2);
  EXPECT_EQ(j["bridge_dropped"], 3);
  EXPECT_EQ(j["status"], "ended");
}

}  // namespace
}  // namespace democap::web
