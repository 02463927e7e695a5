// Unit tests of server/core pieces that need no server: validation, queues,
// the CSV layout, the flag parser and the tick scheduler's timing.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "server/common/clock.h"
#include "server/common/flags.h"
#include "server/core/csv_export.h"
#include "server/core/hand_validation.h"
#include "server/core/queues.h"
#include "server/core/transforms.h"

namespace democap::core {
namespace {

democap::v1::Hand ValidHand() {
  democap::v1::Hand h;
  h.set_side(democap::v1::HAND_SIDE_RIGHT);
  h.mutable_palm_position_m()->set_y(0.2);
  h.mutable_palm_orientation()->set_w(1);
  for (int d = 0; d < 5; ++d) {
    auto* digit = h.add_digits();
    for (int b = 0; b < 4; ++b) {
      auto* bone = digit->add_bones();
      bone->mutable_rotation()->set_w(1);
      bone->set_width_m(0.01);
    }
  }
  return h;
}

TEST(HandValidation, AcceptsAValidHandAndNamesEachBadField) {
  democap::v1::HandFrame f;
  *f.add_hands() = ValidHand();
  EXPECT_TRUE(ValidateHandFrame(f).ok());

  auto expect_bad = [&](auto mutate, const std::string& field) {
    democap::v1::HandFrame g = f;
    mutate(&g);
    Status s = ValidateHandFrame(g);
    EXPECT_EQ(s.code(), Code::kInvalidArgument) << field;
    EXPECT_EQ(s.message().rfind(field, 0), 0u) << s.message();
  };
  expect_bad([](auto* g) { g->mutable_hands(0)->mutable_palm_position_m()->set_z(NAN); },
             "hands[0].palm_position_m.z");
  expect_bad([](auto* g) { g->mutable_hands(0)->mutable_palm_position_m()->set_z(INFINITY); },
             "hands[0].palm_position_m.z");
  expect_bad([](auto* g) { g->mutable_hands(0)->mutable_palm_orientation()->set_w(1.01); },
             "hands[0].palm_orientation");
  expect_bad([](auto* g) { g->mutable_hands(0)->set_grab_strength(1.5); },
             "hands[0].grab_strength");
  expect_bad([](auto* g) { g->mutable_hands(0)->set_side(democap::v1::HAND_SIDE_UNSPECIFIED); },
             "hands[0].side");
  expect_bad([](auto* g) { g->mutable_hands(0)->mutable_digits()->RemoveLast(); },
             "hands[0].digits");
  expect_bad(
      [](auto* g) { g->mutable_hands(0)->mutable_digits(4)->mutable_bones(3)->set_width_m(-1); },
      "hands[0].digits[4].bones[3].width_m");
  expect_bad([](auto* g) { *g->add_hands() = g->hands(0); }, "hands[1].side");
  expect_bad([](auto* g) { g->mutable_tracker_pose()->mutable_orientation()->set_x(2); },
             "tracker_pose.orientation");
  // Just inside the tolerance passes, just outside fails.
  democap::v1::HandFrame g = f;
  g.mutable_hands(0)->mutable_palm_orientation()->set_w(1.0009);
  EXPECT_TRUE(ValidateHandFrame(g).ok());
  g.mutable_hands(0)->mutable_palm_orientation()->set_w(1.0011);
  EXPECT_FALSE(ValidateHandFrame(g).ok());
}

TEST(FrameQueue, DropsOldestWhenFullAndCountsIt) {
  FrameQueue q(3);
  for (int i = 0; i < 5; ++i) {
    auto f = std::make_shared<democap::v1::Frame>();
    f->set_tick(i);
    q.Push(f);
  }
  auto a = q.Pop(std::chrono::milliseconds(0));
  ASSERT_TRUE(a);
  EXPECT_EQ(a->frame->tick(), 2);
  EXPECT_EQ(a->dropped_before, 2);
  auto b = q.Pop(std::chrono::milliseconds(0));
  EXPECT_EQ(b->dropped_before, 0);
  EXPECT_EQ(q.dropped_total(), 2);
  q.Close();
  EXPECT_TRUE(q.Pop(std::chrono::milliseconds(0)));
  EXPECT_FALSE(q.Pop(std::chrono::milliseconds(0)));
  EXPECT_TRUE(q.closed_and_empty());
}

TEST(CsvExporter, HeaderAndRowsHaveTheSameColumnsAndUntrackedHandsAreEmpty) {
  CsvExporter csv({"wing", "body"});
  const std::string header = csv.Header();
  auto commas = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  EXPECT_EQ(static_cast<size_t>(commas(header) + 1), csv.columns());
  democap::v1::Frame f;
  f.set_tick(7);
  f.set_time_us(140'000);
  *f.add_hands()->mutable_hand() = ValidHand();
  auto* part = f.add_parts();
  part->set_instance("body");
  part->set_grasped_by(democap::v1::GRASP_HOLDER_RIGHT);
  part->mutable_pose()->mutable_orientation()->set_w(1);
  const std::string row = csv.Row(f);
  EXPECT_EQ(commas(row), commas(header));
  EXPECT_EQ(row.rfind("0.140,7,0,,", 0), 0u) << row.substr(0, 40);  // left hand empty
  // Then the mapping columns: the left's 9 empty, the right in position
  // mode (no mapping) with its tracked palm, no target distance.
  EXPECT_NE(row.find(",right" + std::string(10, ',') + "position,"), std::string::npos) << row;
  EXPECT_EQ(row.substr(row.size() - 2), ",\n");
}

TEST(Transforms, HandMovesRigidlyWithTheTrackerPose) {
  auto h = ValidHand();
  h.mutable_digits(1)->mutable_bones(3)->mutable_next_joint_m()->set_x(0.05);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(0, 0.5, 0));
  T.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()));
  TransformHand(T, &h);
  EXPECT_NEAR(h.palm_position_m().y(), 0.7, 1e-12);
  const auto& tip = h.digits(1).bones(3).next_joint_m();
  EXPECT_NEAR(tip.z(), -0.05, 1e-12);  // x rotated 90° about y goes to -z
  EXPECT_NEAR(tip.y(), 0.5, 1e-12);
  const auto q = ToEigen(h.palm_orientation());
  EXPECT_NEAR(q.norm(), 1, 1e-12);
}

TEST(Flags, ParsesValuesSwitchesAndRejectsUnknownOptions) {
  Flags f("x", "y");
  f.Add("db", "PATH", "a.db", "database");
  f.Add("loop", "", "", "switch");
  const char* argv[] = {"prog", "--db=b.db", "--loop", "pos"};
  ASSERT_TRUE(f.Parse(4, const_cast<char**>(argv)).ok());
  EXPECT_EQ(f.Get("db"), "b.db");
  EXPECT_TRUE(f.GetBool("loop"));
  ASSERT_EQ(f.positionals().size(), 1u);
  Flags g("x", "y");
  g.Add("db", "PATH", "a.db", "database");
  const char* bad[] = {"prog", "--nope"};
  Status s = g.Parse(2, const_cast<char**>(bad));
  EXPECT_NE(s.message().find("--nope"), std::string::npos);
  const char* missing[] = {"prog", "--db"};
  Flags h("x", "y");
  h.Add("db", "PATH", "a.db", "database");
  EXPECT_NE(h.Parse(2, const_cast<char**>(missing)).message().find("needs a value"),
            std::string::npos);
  EXPECT_NE(h.Help().find("--db PATH"), std::string::npos);
}

}  // namespace
}  // namespace democap::core
