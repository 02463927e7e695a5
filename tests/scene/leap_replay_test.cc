// A real Leap Motion recording (tests/data/leap/pinch.json: one right hand
// pinching thumb and index together in the air, 2.7 s at ~114 fps) streamed
// tick by tick over a part placed where the two fingertips meet, as a session
// would apply it (one sample per 20 ms tick, the latest at or before the
// tick's time). The scene must run it cleanly: finite poses, the part never
// in the table, finger contacts that do not flicker, contacts present
// whenever a fingertip is inside the part, and one grasp and one release.
#include <gtest/gtest.h>

#include <map>

#include "clients/leap/leap_json.h"
#include "scene_harness.h"

namespace democap::testing {
namespace {

using democap::v1::FINGER_INDEX;
using democap::v1::FINGER_THUMB;
using democap::v1::HAND_SIDE_RIGHT;

// An upright 2 × 3 × 1 cm plate (thin along z, the pinch axis at closure)
// resting on the table at the origin. Small enough that the thumb, which
// starts 3 cm from where the tips meet, arrives on it rather than starting in it.
const Eigen::Vector3d kHalf(0.01, 0.015, 0.005);
const Eigen::Vector3d kCentre(0, 0.015, 0);
constexpr char kPlate[] = R"pb(
  name: "plate"
  classes { name: "plate" mesh: "box:0.01,0.015,0.005" }
  instances {
    name: "plate"
    part_class: "plate"
    initial_pose { position_m { y: 0.015 } }
  }
)pb";

Eigen::Vector3d Tip(const Hand& h, int digit) {
  return core::ToEigen(h.digits(digit).bones(3).next_joint_m());
}

// Signed distance from the distal bone's capsule surface to the solid box
// (negative: that deep inside), sampling the bone's axis every ~0.5 mm.
double CapsuleToBox(const Hand& h, int digit, const Eigen::Isometry3d& T_world_box,
                    const Eigen::Vector3d& half) {
  const auto& bone = h.digits(digit).bones(3);
  const Eigen::Vector3d a = T_world_box.inverse() * core::ToEigen(bone.prev_joint_m());
  const Eigen::Vector3d b = T_world_box.inverse() * core::ToEigen(bone.next_joint_m());
  const double radius = std::max(0.004, bone.width_m() / 2);  // as PhysicsScene makes the bone
  double best = 1e9;
  for (int i = 0; i <= 60; ++i) {
    const Eigen::Vector3d q = (a + (b - a) * (i / 60.0)).cwiseAbs();
    const Eigen::Vector3d out = (q - half).cwiseMax(0.0);
    const double d = out.norm() > 0 ? out.norm() : (q - half).maxCoeff();
    best = std::min(best, d);
  }
  return best - radius;
}

TEST(SceneLeapReplay, PinchRecordingOverAPlateRunsCleanlyWithStableContacts) {
  auto rec = leap::LoadLeapJson(DEMOCAP_SOURCE_DIR "/tests/data/leap/pinch.json");
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  ASSERT_GT(rec->frames.size(), 300u);

  // Where the fingertips meet: the midpoint of thumb and index tips in the
  // frame where they are closest. The whole recording is moved so that this
  // point is the plate's centre (the palm is then ~4 cm above the table).
  double closest = 1e9;
  Eigen::Vector3d meet = Eigen::Vector3d::Zero();
  for (const auto& f : rec->frames)
    for (const auto& h : f.frame.hands()) {
      const double d = (Tip(h, 0) - Tip(h, 1)).norm();
      if (d < closest) {
        closest = d;
        meet = (Tip(h, 0) + Tip(h, 1)) / 2;
      }
    }
  const Eigen::Isometry3d T_world_tracker(Eigen::Translation3d(kCentre - meet));

  auto model = ModelFromText(kPlate);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  const int ticks = static_cast<int>(rec->duration_us / 20'000) + 1;
  size_t next = 0;
  std::optional<Hand> hand;
  std::map<int, int> transitions;  // finger -> touching on/off changes
  std::map<int, bool> was_touching;
  int inside_ticks = 0, grasps = 0, releases = 0, grasped_ticks = 0;
  double lowest_m = 1;
  for (int t = 0; t < ticks + 30; ++t) {
    // The latest sample at or before this tick's time; none after the end.
    while (next < rec->frames.size() && rec->frames[next].t_us <= t * 20'000) {
      const auto& hf = rec->frames[next++].frame;
      hand.reset();
      for (const auto& h : hf.hands())
        if (h.side() == HAND_SIDE_RIGHT) hand = h;
      if (hand) core::TransformHand(T_world_tracker, &*hand);
    }
    if (t >= ticks) hand.reset();
    const Frame f = d.StepRight(hand);
    ASSERT_EQ(f.parts_size(), 1);
    const Eigen::Isometry3d pose = d.scene().PartPose(0);
    ASSERT_TRUE(Finite(pose)) << "tick " << t;
    // Lowest corner of the plate.
    const double low = pose.translation().y() - (pose.rotation().row(1).cwiseAbs() * kHalf)(0);
    lowest_m = std::min(lowest_m, low);
    grasps += static_cast<int>(EventsOf(f, democap::v1::EVENT_KIND_GRASP).size());
    releases += static_cast<int>(EventsOf(f, democap::v1::EVENT_KIND_RELEASE).size());
    grasped_ticks += f.parts(0).grasped_by() != democap::v1::GRASP_HOLDER_NONE;
    for (int finger : {FINGER_THUMB, FINGER_INDEX}) {
      const bool touching =
          Touches(f, HAND_SIDE_RIGHT, static_cast<democap::v1::Finger>(finger), "plate");
      if (touching != was_touching[finger]) ++transitions[finger];
      was_touching[finger] = touching;
      // A fingertip 1 mm or more inside the plate must be reported touching it.
      if (hand && CapsuleToBox(*hand, finger, pose, kHalf) <= -0.001) {
        ++inside_ticks;
        EXPECT_TRUE(touching) << "tick " << t << " finger " << finger << " is "
                              << -CapsuleToBox(*hand, finger, pose, kHalf) * 1000
                              << " mm inside the plate";
      }
    }
  }
  // The tips do close on the plate for a good part of the pinch (so the
  // contact checks above are not vacuous) ...
  EXPECT_GT(inside_ticks, 40);
  EXPECT_EQ(grasps, 1);
  EXPECT_EQ(releases, 1);
  EXPECT_GT(grasped_ticks, 20);
  // ... each finger's contact comes once and goes once: 2 changes. One spare
  // on/off pair per finger is allowed for a tip grazing the plate's edge as
  // it arrives or leaves; a collider that loses contact between its spheres
  // would flicker many times over the ~60 ticks of contact.
  for (int finger : {FINGER_THUMB, FINGER_INDEX}) {
    EXPECT_GE(transitions[finger], 2) << "finger " << finger;
    EXPECT_LE(transitions[finger], 4) << "finger " << finger;
    RecordProperty("transitions_finger_" + std::to_string(finger),
                   std::to_string(transitions[finger]));
  }
  // Never in the table (1 mm of solver slop allowed), back on it at the end.
  EXPECT_GT(lowest_m, -0.001);
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), kCentre.y(), 0.001);
  RecordProperty("inside_ticks", std::to_string(inside_ticks));
  RecordProperty("grasped_ticks", std::to_string(grasped_ticks));
  RecordProperty("lowest_mm", std::to_string(lowest_m * 1000));
}

}  // namespace
}  // namespace democap::testing
