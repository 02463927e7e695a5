// The workcell spec's checks (server/robot/workcell_spec.h): a good spec
// passes with its defaults filled in; each kind of bad spec is refused with
// an error naming the file, the field and the cause.
#include "server/robot/workcell_spec.h"

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

namespace democap::robot {
namespace {

namespace fs = std::filesystem;
namespace v1 = democap::v1;

const std::string kUrdf =
    std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/models/kr5/kr5_sixx_r650.urdf";
constexpr char kFile[] = "cell/workcell.textproto";

std::string GoodText() {
  return R"(
name: "test-cell"
description: "a KR5 beside the fixture"
robots {
  name: "kr5"
  urdf: ")" +
         kUrdf +
         R"("
  base_pose { position_m { x: 0 y: 0 z: -0.45 } orientation { w: 0.7071067811865476 x: -0.7071067811865476 } }
  flange_link: "palm"
  tcp_offset { position_m { x: 0.1 } }
  gripper { stroke_m: 0.08 finger_length_m: 0.05 finger_width_m: 0.02 }
  hand: HAND_ROLE_RIGHT
  home_rad: [0, 0, 0, 0, 0, 0]
  controller_offset_rad: [0, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]
  controller_sign: [-1, 1, 1, -1, 1, -1]
}
fixture_pose { position_m { x: 0 y: 0 z: 0 } }
obstacles { name: "post" pose { position_m { x: 0.5 } } box_half_extents_m { x: 0.05 y: 0.5 z: 0.05 } }
table_half_extents_m { x: 0.4 y: 0.02 z: 0.3 }
language: PROGRAM_LANGUAGE_KRL
)";
}

v1::WorkcellSpec Good() {
  v1::WorkcellSpec spec;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(GoodText(), &spec));
  return spec;
}

TEST(WorkcellSpec, GoodSpecPassesWithDefaultsFilledIn) {
  auto spec = CheckWorkcellSpec(Good(), "/nowhere/cell", kFile);
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->name(), "test-cell");
  EXPECT_DOUBLE_EQ(spec->control_cycle_s(), kDefaultControlCycleS);
  EXPECT_DOUBLE_EQ(spec->max_tool_speed_m_s(), kDefaultMaxToolSpeedMS);
  EXPECT_DOUBLE_EQ(spec->max_tool_accel_m_s2(), kDefaultMaxToolAccelMS2);
  EXPECT_DOUBLE_EQ(spec->robots(0).max_tool_speed_m_s(), kDefaultMaxToolSpeedMS);
  EXPECT_DOUBLE_EQ(spec->robots(0).max_tool_accel_m_s2(), kDefaultMaxToolAccelMS2);
  EXPECT_EQ(spec->robots(0).gripper().kind(), v1::GRIPPER_KIND_PARALLEL);
  EXPECT_EQ(spec->robots(0).tcp_offset().orientation().w(), 1.0);
  EXPECT_EQ(spec->language(), v1::PROGRAM_LANGUAGE_KRL);
}

TEST(WorkcellSpec, CellFiguresPassDownToRobotsAndNameDefaultsToTheFolder) {
  v1::WorkcellSpec in = Good();
  in.clear_name();
  in.clear_language();
  in.set_control_cycle_s(0.012);
  in.set_max_tool_speed_m_s(0.1);
  in.set_max_tool_accel_m_s2(0.5);
  in.mutable_robots(0)->set_max_tool_accel_m_s2(0.3);
  auto spec = CheckWorkcellSpec(in, "/nowhere/my-cell", kFile);
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->name(), "my-cell");
  EXPECT_EQ(spec->language(), v1::PROGRAM_LANGUAGE_JSON);
  EXPECT_DOUBLE_EQ(spec->control_cycle_s(), 0.012);
  EXPECT_DOUBLE_EQ(spec->robots(0).max_tool_speed_m_s(), 0.1);
  EXPECT_DOUBLE_EQ(spec->robots(0).max_tool_accel_m_s2(), 0.3);
}

struct BadCase {
  const char* what;
  std::function<void(v1::WorkcellSpec*)> edit;
  std::string error;  // the whole message
};

class BadSpec : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadSpec, IsRefusedNamingFileFieldAndCause) {
  v1::WorkcellSpec spec = Good();
  GetParam().edit(&spec);
  auto r = CheckWorkcellSpec(spec, "/nowhere/cell", kFile);
  ASSERT_FALSE(r.ok()) << GetParam().what;
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_EQ(r.status().message(), GetParam().error);
}

v1::RobotSpec* R(v1::WorkcellSpec* s) { return s->mutable_robots(0); }

const BadCase kBadCases[] = {
    {"no robot", [](auto* s) { s->clear_robots(); },
     "cell/workcell.textproto: robots: a workcell needs at least one robot"},
    {"urdf missing", [](auto* s) { R(s)->set_urdf("x.urdf"); },
     "cell/workcell.textproto: robots[0].urdf: file 'x.urdf' not found"},
    {"urdf empty", [](auto* s) { R(s)->clear_urdf(); },
     "cell/workcell.textproto: robots[0].urdf: missing"},
    {"robot name empty", [](auto* s) { R(s)->clear_name(); },
     "cell/workcell.textproto: robots[0].name: missing"},
    {"robot twice", [](auto* s) { *s->add_robots() = s->robots(0); },
     "cell/workcell.textproto: robots[1].name: robot 'kr5' defined twice"},
    {"base quaternion", [](auto* s) { R(s)->mutable_base_pose()->mutable_orientation()->set_w(2); },
     "cell/workcell.textproto: robots[0].base_pose.orientation: not a unit quaternion (norm "
     "2.12132)"},
    {"base position", [](auto* s) { R(s)->mutable_base_pose()->mutable_position_m()->set_y(NAN); },
     "cell/workcell.textproto: robots[0].base_pose.position_m: not finite"},
    {"tcp quaternion",
     [](auto* s) { R(s)->mutable_tcp_offset()->mutable_orientation()->set_x(0.5); },
     "cell/workcell.textproto: robots[0].tcp_offset.orientation: not a unit quaternion (norm "
     "0.5)"},
    {"flange", [](auto* s) { R(s)->clear_flange_link(); },
     "cell/workcell.textproto: robots[0].flange_link: missing"},
    {"no gripper", [](auto* s) { R(s)->clear_gripper(); },
     "cell/workcell.textproto: robots[0].gripper: missing (a robot carries the parts it "
     "assembles)"},
    {"stroke 0", [](auto* s) { R(s)->mutable_gripper()->set_stroke_m(0); },
     "cell/workcell.textproto: robots[0].gripper.stroke_m: must be positive, not 0"},
    {"stroke negative", [](auto* s) { R(s)->mutable_gripper()->set_stroke_m(-0.01); },
     "cell/workcell.textproto: robots[0].gripper.stroke_m: must be positive, not -0.01"},
    {"finger length", [](auto* s) { R(s)->mutable_gripper()->set_finger_length_m(-1); },
     "cell/workcell.textproto: robots[0].gripper.finger_length_m: must not be negative, not -1"},
    {"home not finite", [](auto* s) { R(s)->set_home_rad(2, INFINITY); },
     "cell/workcell.textproto: robots[0].home_rad[2]: not finite"},
    {"robot speed", [](auto* s) { R(s)->set_max_tool_speed_m_s(-0.2); },
     "cell/workcell.textproto: robots[0].max_tool_speed_m_s: must be positive (0: 0.25), not "
     "-0.2"},
    {"robot accel", [](auto* s) { R(s)->set_max_tool_accel_m_s2(NAN); },
     "cell/workcell.textproto: robots[0].max_tool_accel_m_s2: must be positive (0: 1), not nan"},
    {"controller sign", [](auto* s) { R(s)->set_controller_sign(1, 0.5); },
     "cell/workcell.textproto: robots[0].controller_sign[1]: must be 1 or -1, not 0.5"},
    {"controller offset", [](auto* s) { R(s)->set_controller_offset_rad(4, NAN); },
     "cell/workcell.textproto: robots[0].controller_offset_rad[4]: not finite"},
    {"cycle negative", [](auto* s) { s->set_control_cycle_s(-0.004); },
     "cell/workcell.textproto: control_cycle_s: must be positive (0: 0.004), not -0.004"},
    {"cycle huge", [](auto* s) { s->set_control_cycle_s(0.5); },
     "cell/workcell.textproto: control_cycle_s: 0.5 s is no robot's control cycle (at most 0.1 "
     "s)"},
    {"cell speed", [](auto* s) { s->set_max_tool_speed_m_s(-1); },
     "cell/workcell.textproto: max_tool_speed_m_s: must be positive (0: 0.25), not -1"},
    {"cell accel", [](auto* s) { s->set_max_tool_accel_m_s2(-3); },
     "cell/workcell.textproto: max_tool_accel_m_s2: must be positive (0: 1), not -3"},
    {"fixture quaternion",
     [](auto* s) {
       s->mutable_fixture_pose()->mutable_orientation()->set_w(1);
       s->mutable_fixture_pose()->mutable_orientation()->set_z(1);
     },
     "cell/workcell.textproto: fixture_pose.orientation: not a unit quaternion (norm 1.41421)"},
    {"table", [](auto* s) { s->mutable_table_half_extents_m()->set_y(-0.02); },
     "cell/workcell.textproto: table_half_extents_m: must not be negative"},
    {"obstacle shape", [](auto* s) { s->mutable_obstacles(0)->clear_shape(); },
     "cell/workcell.textproto: obstacles[0]: no shape (give box_half_extents_m or mesh)"},
    {"obstacle box",
     [](auto* s) { s->mutable_obstacles(0)->mutable_box_half_extents_m()->set_z(0); },
     "cell/workcell.textproto: obstacles[0].box_half_extents_m: every half extent must be "
     "positive"},
    {"obstacle mesh", [](auto* s) { s->mutable_obstacles(0)->set_mesh("nope.stl"); },
     "cell/workcell.textproto: obstacles[0].mesh: file 'nope.stl' not found"},
    {"obstacle name", [](auto* s) { s->mutable_obstacles(0)->clear_name(); },
     "cell/workcell.textproto: obstacles[0].name: missing"},
    {"obstacle twice", [](auto* s) { *s->add_obstacles() = s->obstacles(0); },
     "cell/workcell.textproto: obstacles[1].name: obstacle 'post' defined twice"},
    {"obstacle pose",
     [](auto* s) { s->mutable_obstacles(0)->mutable_pose()->mutable_orientation()->set_w(0.5); },
     "cell/workcell.textproto: obstacles[0].pose.orientation: not a unit quaternion (norm 0.5)"},
};

INSTANTIATE_TEST_SUITE_P(EachKind, BadSpec, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& p) {
                           std::string name = p.param.what;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

class SpecFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("democap-workcell-spec-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_ / "cell");
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const std::string& text) { std::ofstream(dir_ / "cell" / kWorkcellFile) << text; }
  fs::path dir_;
};

TEST_F(SpecFile, ReadsTheTextFormat) {
  Write(GoodText());
  auto spec = ReadWorkcellSpec((dir_ / "cell").string());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->robots(0).name(), "kr5");
  EXPECT_EQ(spec->robots(0).controller_sign_size(), 6);
}

TEST_F(SpecFile, ParseErrorNamesFileLineAndField) {
  Write("name: \"c\"\nrobot { name: \"kr5\" }\n");
  auto spec = ReadWorkcellSpec((dir_ / "cell").string());
  ASSERT_FALSE(spec.ok());
  EXPECT_EQ(spec.status().code(), Code::kInvalidArgument);
  EXPECT_EQ(spec.status().message().rfind("cell/workcell.textproto: line 2, column ", 0), 0u)
      << spec.status().message();
  EXPECT_NE(spec.status().message().find("\"robot\""), std::string::npos)
      << spec.status().message();
}

TEST_F(SpecFile, MissingFileIsNotFound) {
  auto spec = ReadWorkcellSpec((dir_ / "nothing").string());
  ASSERT_FALSE(spec.ok());
  EXPECT_EQ(spec.status().code(), Code::kNotFound);
  EXPECT_NE(spec.status().message().find("workcell.textproto: cannot be opened"),
            std::string::npos);
}

TEST_F(SpecFile, ObstacleMeshThatDoesNotLoadIsNamed) {
  std::ofstream(dir_ / "cell" / "junk.stl") << "not a mesh";
  v1::WorkcellSpec spec = Good();
  spec.mutable_obstacles(0)->set_mesh("junk.stl");
  auto r = CheckWorkcellSpec(spec, (dir_ / "cell").string(), kFile);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message().rfind("cell/workcell.textproto: obstacles[0].mesh: ", 0), 0u)
      << r.status().message();
}

}  // namespace
}  // namespace democap::robot
