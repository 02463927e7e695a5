// Re-simulation is bit for bit (DESIGN "Inputs are aligned to ticks";
// core::SceneSimulator's contract): the same stream of hands into two fresh
// scenes, each from its own freshly built model, gives byte-identical frames.
#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "scene_harness.h"
#include "scripted_hand.h"

namespace democap::testing {
namespace {

using democap::v1::HAND_SIDE_LEFT;
using democap::v1::HAND_SIDE_RIGHT;

constexpr char kSpec[] = R"pb(
  name: "determinism"
  classes { name: "cube" mesh: "box:0.02,0.02,0.02" }
  classes { name: "can" mesh: "cylinder:0.02,0.02" }
  instances {
    name: "held"
    part_class: "cube"
    initial_pose { position_m { x: -0.1 y: 0.02 } }
  }
  instances {
    name: "free"
    part_class: "cube"
    initial_pose { position_m { y: 0.02 } }
  }
  instances {
    name: "can"
    part_class: "can"
    initial_pose {
      position_m { x: 0.1 y: 0.02 z: 0.1 }
      orientation { w: 0.70710678118654752 x: -0.70710678118654752 }
    }
  }
)pb";

// A demonstration with everything the scene does: settle; the right hand
// grasps `held`, lifts it, pushes it into `free`, turns, puts it down and
// lets go; the left hand appears, pinches the can, is lost mid-grasp and
// the can falls. Hand positions carry seeded noise of ±0.5 mm per axis.
std::vector<core::TickHands> Stream(double perturb_m = 0, int perturb_tick = -1) {
  std::mt19937_64 rng(20240613);
  std::uniform_real_distribution<double> noise(-0.0005, 0.0005);
  std::vector<core::TickHands> out;
  auto pinch = [&](democap::v1::HandSide side, Eigen::Vector3d at, double yaw, double gap) {
    at += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    if (static_cast<int>(out.size()) == perturb_tick) at.x() += perturb_m;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = at;
    return ScriptedPinchAt(side, T, gap);
  };
  const Eigen::Vector3d held(-0.1, 0.02, 0), can(0.1, 0.02, 0.1);
  for (int i = 0; i < 20; ++i) out.emplace_back();
  for (int i = 0; i < 10; ++i)
    out.push_back({std::nullopt, pinch(HAND_SIDE_RIGHT, held, 0, 0.039)});
  for (int i = 1; i <= 60; ++i) {
    const double s = i / 60.0;
    const Eigen::Vector3d at =
        held + Eigen::Vector3d(0.09 * s, 0.002 + 0.01 * std::sin(M_PI * s), 0);
    out.push_back({std::nullopt, pinch(HAND_SIDE_RIGHT, at, 0.3 * s, 0.039)});
  }
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d at = held + Eigen::Vector3d(0.09, 0.002, 0);
    out.push_back({pinch(HAND_SIDE_LEFT, can + Eigen::Vector3d(0, 0.05, 0), 0, 0.07),
                   pinch(HAND_SIDE_RIGHT, at, 0.3, 0.07)});
  }
  for (int i = 0; i < 10; ++i) out.push_back({pinch(HAND_SIDE_LEFT, can, 0, 0.039), std::nullopt});
  for (int i = 1; i <= 20; ++i)
    out.push_back({pinch(HAND_SIDE_LEFT, can + Eigen::Vector3d(0, 0.003 * i, 0), 0.02 * i, 0.039),
                   std::nullopt});
  for (int i = 0; i < 60; ++i) out.emplace_back();
  return out;
}

struct RunResult {
  std::vector<std::string> frames;  // Frame::SerializeAsString per tick
  std::vector<std::string> parts;   // the parts' states alone, per tick
  int grasps = 0, releases = 0;
};

RunResult Simulate(const std::vector<core::TickHands>& stream) {
  democap::v1::AssemblySpec spec;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(kSpec, &spec));
  // A fresh collider cache: the colliders are rebuilt for each run too.
  auto model = scene::BuildAssemblyModel(spec, ".", "test",
                                         std::make_shared<geometry::PointColliderCache>());
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  SceneDriver d(**model);
  RunResult r;
  for (const auto& hands : stream) {
    const Frame f = d.Step(hands.left, hands.right);
    r.frames.push_back(f.SerializeAsString());
    std::string parts;
    for (const auto& p : f.parts()) parts += p.SerializeAsString();
    r.parts.push_back(parts);
    r.grasps += static_cast<int>(EventsOf(f, democap::v1::EVENT_KIND_GRASP).size());
    r.releases += static_cast<int>(EventsOf(f, democap::v1::EVENT_KIND_RELEASE).size());
  }
  return r;
}

size_t Hash(const std::vector<std::string>& v) {
  std::string all;
  for (const auto& s : v) all += s;
  return std::hash<std::string>{}(all);
}

TEST(SceneDeterminism, SameInputStreamGivesBitIdenticalFramesOnTwoRuns) {
  const auto stream = Stream();
  const RunResult a = Simulate(stream);
  const RunResult b = Simulate(stream);
  ASSERT_EQ(a.frames.size(), stream.size());
  ASSERT_EQ(b.frames.size(), stream.size());
  // The stream exercises grasps and releases, including the lost hand's.
  EXPECT_EQ(a.grasps, 2);
  EXPECT_EQ(a.releases, 2);
  int differing = 0, first = -1;
  for (size_t t = 0; t < stream.size(); ++t)
    if (a.frames[t] != b.frames[t]) {
      ++differing;
      if (first < 0) first = static_cast<int>(t);
    }
  EXPECT_EQ(differing, 0) << "first differing tick " << first;
  EXPECT_EQ(Hash(a.frames), Hash(b.frames));
  RecordProperty("frames_hash", std::to_string(Hash(a.frames)));
}

// The comparison above can fail: 1 µm more at one tick of the grasp changes
// the part poses that follow (and nothing before it).
TEST(SceneDeterminism, AMicrometreOfInputChangesThePoses) {
  const int tick = 24;  // the right hand grasps `held`: its pose in the hand is taken here
  const RunResult a = Simulate(Stream());
  const RunResult b = Simulate(Stream(1e-6, tick));
  for (int t = 0; t < tick; ++t) ASSERT_EQ(a.parts[t], b.parts[t]) << "tick " << t;
  int differing = 0;
  for (size_t t = tick; t < a.parts.size(); ++t) differing += a.parts[t] != b.parts[t];
  EXPECT_GT(differing, 100);
  EXPECT_NE(Hash(a.parts), Hash(b.parts));
}

}  // namespace
}  // namespace democap::testing
