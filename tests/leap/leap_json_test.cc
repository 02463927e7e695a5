// Tests of the Leap JSON reader: facts about the five real recordings in
// tests/data/leap/ (README table, skeleton model, conventions of hand.proto)
// and error messages for small hand-made inputs.
#include "clients/leap/leap_json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <tuple>

namespace democap::leap {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;
using nlohmann::json;
using ::testing::AllOf;
using ::testing::HasSubstr;

std::string DataPath(const std::string& file) {
  return std::string(DEMOCAP_SOURCE_DIR) + "/tests/data/leap/" + file;
}

Vector3d V(const democap::v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }
Vector3d V(const json& a) { return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()}; }
Quaterniond Q(const democap::v1::Quat& q) { return Quaterniond(q.w(), q.x(), q.y(), q.z()); }
double Norm(const democap::v1::Quat& q) {
  return std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
}

json ReadJson(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return json::parse(s.str());
}

// Recordings are loaded once per test binary.
const LeapRecording& Recording(const std::string& file) {
  static std::map<std::string, LeapRecording> cache;
  auto it = cache.find(file);
  if (it == cache.end()) {
    Result<LeapRecording> rec = LoadLeapJson(DataPath(file));
    EXPECT_TRUE(rec.ok()) << rec.status().ToString();
    it = cache.emplace(file, rec.ok() ? std::move(rec).value() : LeapRecording{}).first;
  }
  return it->second;
}

struct Expected {
  const char* file;
  int frames;
  double seconds;  // README table, 2 decimals
  int hands;
};

const Expected kRecordings[] = {
    {"wave.json", 111, 0.95, 1},
    {"pinch.json", 307, 2.69, 1},
    {"HandSplay-110fps.json", 288, 2.65, 1},
    {"Waiting-110fps.json", 326, 3.01, 1},
    {"confidence2.json", 368, 3.92, 2},
};

class RecordingTest : public ::testing::TestWithParam<Expected> {
 protected:
  const LeapRecording& rec() const { return Recording(GetParam().file); }
};

TEST_P(RecordingTest, HasTheReadmeFrameCountAndDuration) {
  const Expected& e = GetParam();
  ASSERT_EQ(static_cast<int>(rec().frames.size()), e.frames);
  EXPECT_NEAR(static_cast<double>(rec().duration_us) * 1e-6, e.seconds, 0.005);
  EXPECT_EQ(rec().max_hands, e.hands);
  EXPECT_EQ(rec().path, DataPath(e.file));
  for (const TimedHandFrame& f : rec().frames) EXPECT_EQ(f.frame.hands_size(), e.hands);
}

TEST_P(RecordingTest, FramesAreNumberedAndTimedFromTheFirst) {
  ASSERT_FALSE(rec().frames.empty());
  const int64_t first = rec().frames[0].frame.capture_time_us();
  EXPECT_GT(first, 0);
  for (size_t i = 0; i < rec().frames.size(); ++i) {
    const TimedHandFrame& f = rec().frames[i];
    EXPECT_EQ(f.frame.sequence(), i);
    EXPECT_EQ(f.t_us, f.frame.capture_time_us() - first);
    EXPECT_TRUE(f.frame.session_id().empty());
    EXPECT_FALSE(f.frame.has_tracker_pose());
    if (i > 0) {
      EXPECT_GT(f.t_us, rec().frames[i - 1].t_us);
    }
  }
  EXPECT_EQ(rec().frames.back().t_us, rec().duration_us);
}

TEST_P(RecordingTest, EveryQuaternionIsUnit) {
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      EXPECT_NEAR(Norm(h.palm_orientation()), 1.0, 1e-9);
      for (const democap::v1::Digit& d : h.digits()) {
        for (const democap::v1::Bone& b : d.bones()) EXPECT_NEAR(Norm(b.rotation()), 1.0, 1e-9);
      }
    }
  }
}

TEST_P(RecordingTest, PalmBasisIsMinusNormalAndMinusDirection) {
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      const Quaterniond q = Q(h.palm_orientation());
      const Vector3d n = V(h.palm_normal()), d = V(h.direction());
      EXPECT_NEAR(n.norm(), 1.0, 1e-12);
      EXPECT_NEAR(d.norm(), 1.0, 1e-12);
      // The JSON's normal and direction are perpendicular to ~1e-6 only.
      EXPECT_LT((q * Vector3d::UnitY() + n).norm(), 1e-12);
      EXPECT_LT((q * Vector3d::UnitZ() + d).norm(), 1e-5);
      // x toward the pinky of a right hand, the thumb of a left one.
      const Vector3d to_thumb = V(h.digits(0).bones(1).next_joint_m()) - V(h.palm_position_m());
      const Vector3d to_pinky = V(h.digits(4).bones(0).next_joint_m()) - V(h.palm_position_m());
      const Vector3d x = q * Vector3d::UnitX();
      if (h.side() == democap::v1::HAND_SIDE_RIGHT) {
        EXPECT_GT(x.dot(to_pinky), 0.02);
      } else {
        ASSERT_EQ(h.side(), democap::v1::HAND_SIDE_LEFT);
        EXPECT_GT(x.dot(to_thumb), 0.02);
      }
    }
  }
}

TEST_P(RecordingTest, BonesAreContiguousAndRotationsFollowThem) {
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      ASSERT_EQ(h.digits_size(), 5);
      for (int d = 0; d < 5; ++d) {
        const democap::v1::Digit& digit = h.digits(d);
        ASSERT_EQ(digit.bones_size(), 4);
        for (int b = 0; b < 4; ++b) {
          const democap::v1::Bone& bone = digit.bones(b);
          if (b > 0) {
            const democap::v1::Vec3& prev_next = digit.bones(b - 1).next_joint_m();
            EXPECT_EQ(bone.prev_joint_m().x(), prev_next.x());
            EXPECT_EQ(bone.prev_joint_m().y(), prev_next.y());
            EXPECT_EQ(bone.prev_joint_m().z(), prev_next.z());
          }
          const Vector3d axis = V(bone.next_joint_m()) - V(bone.prev_joint_m());
          const Quaterniond q = Q(bone.rotation());
          if (d == 0 && b == 0) {
            EXPECT_EQ(axis.norm(), 0.0);  // thumb metacarpal: zero length, as in Leap's model
            // ... and oriented as the thumb's proximal bone.
            EXPECT_LT(q.angularDistance(Q(digit.bones(1).rotation())), 1e-9);
          } else {
            EXPECT_LT((q * -Vector3d::UnitZ() - axis.normalized()).norm(), 1e-9);
          }
        }
        if (d > 0) {
          const double metacarpal_m =
              (V(digit.bones(0).next_joint_m()) - V(digit.bones(0).prev_joint_m())).norm();
          EXPECT_GT(metacarpal_m, 0.040);
          EXPECT_LT(metacarpal_m, 0.080);
        }
      }
    }
  }
}

// Bone y: the unit vector perpendicular to the bone closest to the back of
// the hand: always for metacarpals and for the phalanges of a flat finger
// (every bone up to it within 45° of the palm direction); up to sign (the
// far side, for curled bones) for most other bones 30° or more off the
// palm normal ...
TEST_P(RecordingTest, BoneYIsClosestToTheBackOfTheHand) {
  int flat = 0, off_normal = 0, closest_up_to_sign = 0;
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      const Vector3d back = -V(h.palm_normal());
      for (const democap::v1::Digit& digit : h.digits()) {
        bool flat_so_far = true;
        for (int b = 0; b < 4; ++b) {
          const Quaterniond q = Q(digit.bones(b).rotation());
          const Vector3d y = q * Vector3d::UnitY(), z = q * Vector3d::UnitZ();
          const Vector3d p = back - back.dot(z) * z;
          flat_so_far = flat_so_far && -z.dot(V(h.direction())) > std::cos(M_PI / 4);
          if (b == 0 || flat_so_far) {
            EXPECT_LT((y - p.normalized()).norm(), 1e-9) << "bone " << b;
            flat += b > 0;
          } else if (p.norm() >= 0.5) {
            ++off_normal;
            closest_up_to_sign += std::abs(y.dot(p.normalized())) > 1 - 1e-9;
          }
        }
      }
    }
  }
  EXPECT_GT(flat, 0);
  EXPECT_GE(closest_up_to_sign, 0.9 * off_normal);  // 95 % in confidence2.json's fist
}

// ... and, being the dorsal side of the finger, its roll about the bone never
// jumps between frames (less than 45° per 9-37 ms frame interval), not even
// when a curled finger's bones swing past the palm normal. Roll: what remains
// of the change of rotation after the smallest turn of the bone's axis; frames
// where the axis itself turns more than 90° (tracking jumps) are left out.
TEST_P(RecordingTest, BoneRollIsContinuousInTime) {
  std::map<std::tuple<int64_t, int, int>, Quaterniond> last;
  int compared = 0;
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      for (int d = 0; d < 5; ++d) {
        for (int b = 0; b < 4; ++b) {
          const Quaterniond q = Q(h.digits(d).bones(b).rotation());
          auto [it, inserted] = last.try_emplace({h.tracker_hand_id(), d, b}, q);
          const Quaterniond before = it->second;
          it->second = q;
          if (inserted) continue;
          const Vector3d z0 = before * Vector3d::UnitZ(), z1 = q * Vector3d::UnitZ();
          if (z0.dot(z1) < 0) continue;
          const Quaterniond carried = Quaterniond::FromTwoVectors(z0, z1) * before;
          EXPECT_LT(q.angularDistance(carried), 45 * M_PI / 180)
              << "frame " << f.frame.sequence() << " digit " << d << " bone " << b;
          ++compared;
        }
      }
    }
  }
  EXPECT_GT(compared, 0);
}

// Leap's skeleton is rigid per tracked hand: every bone keeps its length.
TEST_P(RecordingTest, BoneLengthsAreConstantOverTheRecording) {
  std::map<std::tuple<int64_t, int, int>, std::pair<double, double>> range;  // min, max (m)
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      for (int d = 0; d < 5; ++d) {
        for (int b = 0; b < 4; ++b) {
          const democap::v1::Bone& bone = h.digits(d).bones(b);
          const double len = (V(bone.next_joint_m()) - V(bone.prev_joint_m())).norm();
          auto [it, inserted] =
              range.try_emplace({h.tracker_hand_id(), d, b}, std::make_pair(len, len));
          it->second.first = std::min(it->second.first, len);
          it->second.second = std::max(it->second.second, len);
        }
      }
    }
  }
  ASSERT_EQ(range.size(), 20u * static_cast<size_t>(GetParam().hands));
  for (const auto& [key, mm] : range) {
    EXPECT_LT(mm.second - mm.first, 0.001) << "hand " << std::get<0>(key) << " digit "
                                           << std::get<1>(key) << " bone " << std::get<2>(key);
  }
}

// The recordings' timeVisible alternates with the device clock; the repaired
// value advances with the frame timestamps.
TEST_P(RecordingTest, TimeVisibleAdvancesWithTheFrameClock) {
  std::map<int64_t, std::pair<int64_t, double>> last;  // tracker id -> t_us, time visible
  for (const TimedHandFrame& f : rec().frames) {
    for (const democap::v1::Hand& h : f.frame.hands()) {
      EXPECT_GE(h.time_visible_s(), 0.0);
      EXPECT_LT(h.time_visible_s(), 60.0);
      auto it = last.find(h.tracker_hand_id());
      if (it != last.end()) {
        const double dt = static_cast<double>(f.t_us - it->second.first) * 1e-6;
        EXPECT_NEAR(h.time_visible_s() - it->second.second, dt, 1e-3)
            << "frame " << f.frame.sequence();
      }
      last[h.tracker_hand_id()] = {f.t_us, h.time_visible_s()};
    }
  }
}

TEST_P(RecordingTest, FieldsAreTheJsonsInMetres) {
  const json doc = ReadJson(DataPath(GetParam().file));
  const json& frames = doc["frames"];
  ASSERT_EQ(frames.size(), rec().frames.size());
  for (size_t i = 0; i < frames.size(); i += 7) {
    const democap::v1::HandFrame& out = rec().frames[i].frame;
    ASSERT_EQ(static_cast<size_t>(out.hands_size()), frames[i]["hands"].size());
    for (int k = 0; k < out.hands_size(); ++k) {
      const json& jh = frames[i]["hands"][k];
      const democap::v1::Hand& h = out.hands(k);
      EXPECT_EQ(h.tracker_hand_id(), jh["id"].get<int64_t>());
      EXPECT_LT((V(h.palm_velocity_m_s()) - V(jh["palmVelocity"]) / 1000).norm(), 1e-12);
      EXPECT_EQ(h.grab_strength(), jh["grabStrength"].get<double>());
      EXPECT_EQ(h.pinch_strength(), jh["pinchStrength"].get<double>());
      EXPECT_EQ(h.confidence(), jh["confidence"].get<double>());
      EXPECT_GT(h.palm_width_m(), 0.070);  // estimated from the knuckles: no palmWidth here
      EXPECT_LT(h.palm_width_m(), 0.110);
      for (const json& p : frames[i]["pointables"]) {
        if (p["handId"] != jh["id"]) continue;
        const democap::v1::Digit& d = h.digits(p["type"].get<int>());
        EXPECT_EQ(d.extended(), p["extended"].get<bool>());
        EXPECT_LT((V(d.bones(1).prev_joint_m()) - V(p["mcpPosition"]) / 1000).norm(), 1e-12);
        EXPECT_LT((V(d.bones(2).prev_joint_m()) - V(p["pipPosition"]) / 1000).norm(), 1e-12);
        EXPECT_LT((V(d.bones(3).prev_joint_m()) - V(p["dipPosition"]) / 1000).norm(), 1e-12);
        EXPECT_LT((V(d.bones(3).next_joint_m()) - V(p["tipPosition"]) / 1000).norm(), 1e-12);
        for (const democap::v1::Bone& b : d.bones()) {
          EXPECT_NEAR(b.width_m(), p["width"].get<double>() / 1000, 1e-15);
        }
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Recordings, RecordingTest, ::testing::ValuesIn(kRecordings),
                         [](const ::testing::TestParamInfo<Expected>& param_info) {
                           std::string name = param_info.param.file;
                           name = name.substr(0, name.find_first_of(".-"));
                           return name;
                         });

TEST(Pinch, RightPalmPositionIsTheJsonsDividedBy1000) {
  const LeapRecording& rec = Recording("pinch.json");
  const json doc = ReadJson(DataPath("pinch.json"));
  ASSERT_EQ(doc["frames"].size(), rec.frames.size());
  for (size_t i : {size_t{0}, size_t{1}, size_t{77}, size_t{153}, size_t{229}, size_t{306}}) {
    const json& jh = doc["frames"][i]["hands"][0];
    ASSERT_EQ(jh["type"], "right");
    const democap::v1::Hand& h = rec.frames[i].frame.hands(0);
    EXPECT_EQ(h.side(), democap::v1::HAND_SIDE_RIGHT);
    EXPECT_NEAR(h.palm_position_m().x(), jh["palmPosition"][0].get<double>() / 1000, 1e-12);
    EXPECT_NEAR(h.palm_position_m().y(), jh["palmPosition"][1].get<double>() / 1000, 1e-12);
    EXPECT_NEAR(h.palm_position_m().z(), jh["palmPosition"][2].get<double>() / 1000, 1e-12);
  }
}

TEST(Pinch, PinchStrengthRisesNearOne) {
  const LeapRecording& rec = Recording("pinch.json");
  ASSERT_FALSE(rec.frames.empty());
  EXPECT_LT(rec.frames.front().frame.hands(0).pinch_strength(), 0.1);
  double most = 0;
  for (const TimedHandFrame& f : rec.frames)
    most = std::max(most, f.frame.hands(0).pinch_strength());
  EXPECT_GT(most, 0.95);
}

// pinch.json's frame 0 has a genuine timeVisible (3.93726 s), frame 1 the
// device clock (12281.6): repaired to frame 0's plus the 8.6 ms between them.
TEST(Pinch, TimeVisibleRepairedFromTheNeighbouringFrame) {
  const LeapRecording& rec = Recording("pinch.json");
  ASSERT_GE(rec.frames.size(), 2u);
  EXPECT_DOUBLE_EQ(rec.frames[0].frame.hands(0).time_visible_s(), 3.93726);
  EXPECT_NEAR(rec.frames[1].frame.hands(0).time_visible_s(), 3.93726 + 0.008597, 1e-9);
}

TEST(Confidence2, OneLeftAndOneRightHandInEveryFrame) {
  const LeapRecording& rec = Recording("confidence2.json");
  ASSERT_EQ(rec.frames.size(), 368u);
  double most_grab = 0;
  for (const TimedHandFrame& f : rec.frames) {
    ASSERT_EQ(f.frame.hands_size(), 2);
    EXPECT_NE(f.frame.hands(0).side(), f.frame.hands(1).side());
    for (const democap::v1::Hand& h : f.frame.hands()) {
      EXPECT_NE(h.side(), democap::v1::HAND_SIDE_UNSPECIFIED);
      most_grab = std::max(most_grab, h.grab_strength());
    }
  }
  EXPECT_EQ(most_grab, 1.0);  // the fist
}

// --- Small hand-made recordings ---------------------------------------------

// A flat hand, palm down, fingers along -z, at palm x = `x`. Knuckles of the
// index..pinky 48 mm apart; the thumb on the left hand's +x side.
json MakeHand(int64_t id, const std::string& type, double x) {
  return {{"id", id},
          {"type", type},
          {"palmPosition", {x, 200.0, 0.0}},
          {"palmNormal", {0.0, -1.0, 0.0}},
          {"direction", {0.0, 0.0, -1.0}},
          {"palmVelocity", {10.0, -20.0, 30.0}},
          {"grabStrength", 0.25},
          {"pinchStrength", 0.5},
          {"confidence", 0.75},
          {"timeVisible", 1.5}};
}

json MakeFinger(int64_t hand_id, int type, const std::string& side, double palm_x) {
  const double ulnar = side == "right" ? 1.0 : -1.0;  // +x toward the pinky of a right hand
  const Vector3d step(0, 0, -1);
  Vector3d mcp, dir = step;
  if (type == 0) {
    mcp = Vector3d(palm_x - ulnar * 40, 195, 20);
    dir = Vector3d(-ulnar, 0, -1).normalized();
  } else {
    mcp = Vector3d(palm_x + ulnar * (-24 + 16.0 * (type - 1)), 200, -20);
  }
  const Vector3d pip = mcp + 40 * dir, dip = pip + 25 * dir, tip = dip + 20 * dir;
  auto arr = [](const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  return {{"handId", hand_id},
          {"id", hand_id * 10 + type},
          {"type", type},
          {"mcpPosition", arr(mcp)},
          {"pipPosition", arr(pip)},
          {"dipPosition", arr(dip)},
          {"tipPosition", arr(tip)},
          {"width", 18.0 - type},
          {"extended", type != 3},
          {"tool", false}};
}

json MakeFrame(int64_t timestamp, const std::vector<std::pair<int64_t, std::string>>& hands) {
  json frame = {{"id", timestamp / 10},
                {"timestamp", timestamp},
                {"hands", json::array()},
                {"pointables", json::array()}};
  double x = -80;
  for (const auto& [id, side] : hands) {
    frame["hands"].push_back(MakeHand(id, side, x));
    for (int t = 0; t < 5; ++t) frame["pointables"].push_back(MakeFinger(id, t, side, x));
    x += 160;
  }
  return frame;
}

json MakeRecording() {
  return {{"metadata", {{"protocolVersion", 6}}},
          {"frames",
           {MakeFrame(1000000, {{7, "right"}}), MakeFrame(1010000, {{7, "right"}}),
            MakeFrame(1020000, {{7, "right"}})}}};
}

Status ParseError(const json& doc) {
  Result<LeapRecording> rec = ParseLeapJson(doc.dump(), "t.json");
  return rec.ok() ? Status::Ok() : rec.status();
}

TEST(ParseLeapJson, MadeUpRecordingConverts) {
  Result<LeapRecording> rec = ParseLeapJson(MakeRecording().dump(), "t.json");
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  ASSERT_EQ(rec->frames.size(), 3u);
  EXPECT_EQ(rec->duration_us, 20000);
  EXPECT_EQ(rec->frames[2].t_us, 20000);
  EXPECT_EQ(rec->frames[2].frame.capture_time_us(), 1020000);
  const democap::v1::Hand& h = rec->frames[0].frame.hands(0);
  EXPECT_EQ(h.side(), democap::v1::HAND_SIDE_RIGHT);
  EXPECT_EQ(h.tracker_hand_id(), 7);
  EXPECT_DOUBLE_EQ(h.palm_position_m().x(), -0.08);
  EXPECT_DOUBLE_EQ(h.palm_velocity_m_s().z(), 0.03);
  EXPECT_EQ(h.grab_strength(), 0.25);
  EXPECT_EQ(h.pinch_strength(), 0.5);
  EXPECT_EQ(h.confidence(), 0.75);
  EXPECT_EQ(h.time_visible_s(), 1.5);
  // Palm down, fingers forward (-z): the palm basis is the identity.
  EXPECT_LT(Q(h.palm_orientation()).angularDistance(Quaterniond::Identity()), 1e-12);
  EXPECT_FALSE(h.digits(3).extended());
  EXPECT_TRUE(h.digits(2).extended());
  EXPECT_DOUBLE_EQ(h.digits(2).bones(0).width_m(), 0.016);
  // A straight finger lying along -z: its phalanges have the palm's basis.
  for (int b = 1; b < 4; ++b) {
    EXPECT_LT(Q(h.digits(2).bones(b).rotation()).angularDistance(Quaterniond::Identity()), 1e-9);
  }
}

// The documented reconstruction: palm width 1.411 × the index–pinky knuckle
// span, carpal points at fixed palm-frame offsets in palm widths.
TEST(ParseLeapJson, MetacarpalBaseFollowsTheDocumentedTemplate) {
  json doc = MakeRecording();
  doc["frames"][0] = MakeFrame(1000000, {{7, "right"}, {8, "left"}});
  Result<LeapRecording> rec = ParseLeapJson(doc.dump(), "t.json");
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  const democap::v1::HandFrame& f = rec->frames[0].frame;
  ASSERT_EQ(f.hands_size(), 2);
  const double pw = 1.411 * 0.048;
  for (const democap::v1::Hand& h : f.hands()) {
    EXPECT_NEAR(h.palm_width_m(), pw, 1e-12);
    const double ulnar = h.side() == democap::v1::HAND_SIDE_RIGHT ? 1.0 : -1.0;
    const Vector3d palm = V(h.palm_position_m());
    // forward = -z, back = +y (palm normal is -y), ulnar = ±x.
    const Vector3d index = V(h.digits(1).bones(0).prev_joint_m()) - palm;
    EXPECT_LT((index - pw * Vector3d(ulnar * -0.138, 0.155, 0.518)).norm(), 1e-12);
    const Vector3d pinky = V(h.digits(4).bones(0).prev_joint_m()) - palm;
    EXPECT_LT((pinky - pw * Vector3d(ulnar * 0.252, 0.058, 0.497)).norm(), 1e-12);
    // The thumb's metacarpal is a point at its mcpPosition.
    EXPECT_EQ(V(h.digits(0).bones(0).prev_joint_m()), V(h.digits(0).bones(0).next_joint_m()));
  }
  EXPECT_EQ(rec->max_hands, 2);
}

TEST(ParseLeapJson, UsesPalmWidthCarpAndBtipPositionsWhenPresent) {
  json doc = MakeRecording();
  json& frame = doc["frames"][0];
  frame["hands"][0]["palmWidth"] = 85.0;
  frame["pointables"][1]["carpPosition"] = {-95.0, 210.0, 40.0};
  frame["pointables"][1]["btipPosition"] = {-104.0, 200.0, -104.0};
  Result<LeapRecording> rec = ParseLeapJson(doc.dump(), "t.json");
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  const democap::v1::Hand& h = rec->frames[0].frame.hands(0);
  EXPECT_DOUBLE_EQ(h.palm_width_m(), 0.085);
  EXPECT_LT((V(h.digits(1).bones(0).prev_joint_m()) - Vector3d(-0.095, 0.21, 0.04)).norm(), 1e-15);
  EXPECT_LT((V(h.digits(1).bones(3).next_joint_m()) - Vector3d(-0.104, 0.2, -0.104)).norm(), 1e-15);
}

TEST(ParseLeapJson, FramesWithoutHandsAreKept) {
  json doc = MakeRecording();
  doc["frames"][1] = {{"id", 5}, {"timestamp", 1010000}, {"hands", json::array()}};
  Result<LeapRecording> rec = ParseLeapJson(doc.dump(), "t.json");
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  ASSERT_EQ(rec->frames.size(), 3u);
  EXPECT_EQ(rec->frames[1].frame.hands_size(), 0);
  EXPECT_EQ(rec->frames[1].frame.sequence(), 1u);
  EXPECT_EQ(rec->frames[2].frame.hands_size(), 1);
  EXPECT_EQ(rec->max_hands, 1);
}

TEST(ParseLeapJson, ToolsAndPointablesOfNoListedHandAreIgnored) {
  json doc = MakeRecording();
  json tool = MakeFinger(7, 1, "right", -80);
  tool["tool"] = true;
  json stray = MakeFinger(99, 2, "right", -80);
  doc["frames"][0]["pointables"].push_back(tool);
  doc["frames"][0]["pointables"].push_back(stray);
  EXPECT_TRUE(ParseError(doc).ok()) << ParseError(doc).ToString();
}

TEST(ParseLeapJson, DeviceClockInTimeVisibleIsRepaired) {
  json doc = MakeRecording();
  doc["frames"][0]["hands"][0]["timeVisible"] = 2.0;
  doc["frames"][1]["hands"][0]["timeVisible"] = 1.01;  // the device clock, in seconds
  doc["frames"][2]["hands"][0]["timeVisible"] = 2.02;
  Result<LeapRecording> rec = ParseLeapJson(doc.dump(), "t.json");
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  EXPECT_DOUBLE_EQ(rec->frames[0].frame.hands(0).time_visible_s(), 2.0);
  EXPECT_NEAR(rec->frames[1].frame.hands(0).time_visible_s(), 2.01, 1e-12);
  EXPECT_DOUBLE_EQ(rec->frames[2].frame.hands(0).time_visible_s(), 2.02);
}

TEST(ParseLeapJson, ConvertHandDirectly) {
  const json frame = MakeFrame(5, {{3, "left"}});
  std::vector<PointableRef> refs;
  for (size_t k = 0; k < frame["pointables"].size(); ++k)
    refs.push_back({&frame["pointables"][k], k});
  std::reverse(refs.begin(), refs.end());  // any order
  Result<democap::v1::Hand> h = ConvertHand(frame["hands"][0], refs, "x: frames[0]", 0);
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  EXPECT_EQ(h->side(), democap::v1::HAND_SIDE_LEFT);
  EXPECT_EQ(h->digits_size(), 5);
  refs.pop_back();  // the thumb
  h = ConvertHand(frame["hands"][0], refs, "x: frames[0]", 0);
  ASSERT_FALSE(h.ok());
  EXPECT_THAT(h.status().message(),
              AllOf(HasSubstr("x: frames[0].hands[0] (id 3)"), HasSubstr("finger type 0 (thumb)")));
}

// --- Errors -------------------------------------------------------------------

TEST(ParseLeapJsonErrors, TruncatedJsonNamesFileAndOffset) {
  const std::string text = MakeRecording().dump();
  Result<LeapRecording> rec = ParseLeapJson(text.substr(0, 200), "cut.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_EQ(rec.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(rec.status().message(),
              HasSubstr("cut.json: malformed JSON at byte offset 200 (line 1, column 201): "));
}

TEST(ParseLeapJsonErrors, SyntaxErrorNamesLineAndColumn) {
  Result<LeapRecording> rec = ParseLeapJson("{\n \"frames\": [\n  {,}\n ]\n}\n", "bad.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_THAT(rec.status().message(),
              AllOf(HasSubstr("bad.json: malformed JSON at byte offset 18 (line 3, column 4): "),
                    HasSubstr("unexpected ','")));
}

TEST(ParseLeapJsonErrors, MissingFrames) {
  Result<LeapRecording> rec = ParseLeapJson(R"({"metadata": {"protocolVersion": 6}})", "m.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_THAT(rec.status().message(), HasSubstr("m.json: \"frames\" is missing"));
  rec = ParseLeapJson(R"({"frames": []})", "m.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_THAT(rec.status().message(), HasSubstr("m.json: frames: empty"));
  rec = ParseLeapJson(R"([1, 2])", "m.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_THAT(rec.status().message(), HasSubstr("expected a JSON object"));
}

TEST(ParseLeapJsonErrors, BadHandType) {
  json doc = MakeRecording();
  doc["frames"][2]["hands"][0]["type"] = "middle";
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("t.json: frames[2].hands[0].type: \"middle\" is neither"));
}

TEST(ParseLeapJsonErrors, TimestampNotIncreasing) {
  json doc = MakeRecording();
  doc["frames"][2]["timestamp"] = 1010000;
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("t.json: frames[2].timestamp: 1010000 is not after frames[1]'s 1010000"));
  doc["frames"][2]["timestamp"] = 1010000.5;
  EXPECT_THAT(ParseError(doc).message(), HasSubstr("frames[2].timestamp: expected an integer"));
}

TEST(ParseLeapJsonErrors, MissingHandField) {
  json doc = MakeRecording();
  doc["frames"][1]["hands"][0].erase("palmNormal");
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("t.json: frames[1].hands[0].palmNormal: missing"));
}

TEST(ParseLeapJsonErrors, MissingPointableField) {
  json doc = MakeRecording();
  doc["frames"][0]["pointables"][3].erase("pipPosition");
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("t.json: frames[0].pointables[3].pipPosition: missing"));
}

TEST(ParseLeapJsonErrors, MissingFinger) {
  json doc = MakeRecording();
  doc["frames"][1]["pointables"].erase(2);  // the middle finger
  EXPECT_THAT(ParseError(doc).message(),
              AllOf(HasSubstr("t.json: frames[1].hands[0] (id 7): no pointable of finger type 2 "
                              "(middle)")));
}

TEST(ParseLeapJsonErrors, RepeatedFinger) {
  json doc = MakeRecording();
  doc["frames"][1]["pointables"][4]["type"] = 3;
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[1].hands[0] (id 7): two pointables of finger type 3 (ring): "
                        "pointables[3] and pointables[4]"));
}

// JSON has no NaN or infinity; a number too large for a double is the way
// a non-finite value gets in.
TEST(ParseLeapJsonErrors, NonFiniteNumber) {
  std::string text = MakeRecording().dump();
  const std::string needle = "[10.0,-20.0,30.0]";  // frame 0's palmVelocity
  const size_t at = text.find(needle);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, needle.size(), "[10.0,-1e999,30.0]");
  Result<LeapRecording> rec = ParseLeapJson(text, "t.json");
  ASSERT_FALSE(rec.ok());
  EXPECT_THAT(rec.status().message(),
              AllOf(HasSubstr("t.json: malformed JSON at byte offset " +
                              std::to_string(at + std::string("[10.0,-1e999").size() - 1)),
                    HasSubstr("number overflow parsing '-1e999'")));
}

TEST(ParseLeapJsonErrors, WrongTypesAndRanges) {
  json doc = MakeRecording();
  doc["frames"][0]["hands"][0]["palmPosition"] = "here";
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[0].hands[0].palmPosition: expected an array of 3 numbers, got "
                        "string"));
  doc = MakeRecording();
  doc["frames"][0]["hands"][0]["palmNormal"] = {0.0, -2.0, 0.0};
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[0].hands[0].palmNormal: not a unit vector (length 2)"));
  doc = MakeRecording();
  doc["frames"][0]["hands"][0]["direction"] = {0.0, -1.0, 0.0};
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[0].hands[0].direction: (nearly) parallel to palmNormal"));
  doc = MakeRecording();
  doc["frames"][0]["hands"][0]["pinchStrength"] = 1.5;
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[0].hands[0].pinchStrength: 1.5 is outside [0, 1]"));
  doc = MakeRecording();
  doc["frames"][0]["pointables"][1]["width"] = 0;
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[0].pointables[1].width: 0 is not positive"));
  doc = MakeRecording();
  doc["frames"][0]["pointables"][1]["type"] = 5;
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[0].pointables[1].type: 5 is not a finger"));
  doc = MakeRecording();
  doc["frames"][0]["hands"] = {{"id", 1}};
  EXPECT_THAT(ParseError(doc).message(), HasSubstr("frames[0].hands: expected an array"));
}

TEST(ParseLeapJsonErrors, TwoHandsOfOneSide) {
  json doc = MakeRecording();
  doc["frames"][1] = MakeFrame(1010000, {{7, "right"}, {8, "right"}});
  EXPECT_THAT(ParseError(doc).message(), HasSubstr("frames[1].hands[1]: a second right hand"));
  doc["frames"][1] = MakeFrame(1010000, {{7, "right"}, {7, "left"}});
  EXPECT_THAT(ParseError(doc).message(),
              HasSubstr("frames[1].hands[1].id: 7 is also hands[0]'s id"));
}

TEST(LoadLeapJson, MissingFileIsNotFound) {
  const std::string path = DataPath("no-such-recording.json");
  Result<LeapRecording> rec = LoadLeapJson(path);
  ASSERT_FALSE(rec.ok());
  EXPECT_EQ(rec.status().code(), Code::kNotFound);
  EXPECT_THAT(rec.status().message(), HasSubstr(path));
  rec = LoadLeapJson(DataPath(""));
  ASSERT_FALSE(rec.ok());
  EXPECT_EQ(rec.status().code(), Code::kIoError);
}

}  // namespace
}  // namespace democap::leap
