// Loading workcells (server/robot/workcell_loader.h): a good folder loads
// with the KR5's kinematics; what needs the robot's joints (home, the
// controller table) is checked against them; kinematics errors are named
// behind the spec's field; a folder of workcells becomes a catalog whose
// NOT_FOUND names the workcells there are.
#include "server/robot/workcell_loader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>

namespace democap::robot {
namespace {

namespace fs = std::filesystem;

const fs::path kModel = fs::path(DEMOCAP_SOURCE_DIR) / "server/workcells/models/kr5";

std::string CellText(const std::string& name, const std::string& urdf,
                     const std::string& extra = "") {
  return "name: \"" + name + "\"\nrobots {\n  name: \"kr5\"\n  urdf: \"" + urdf +
         "\"\n"
         "  base_pose { position_m { z: -0.45 } orientation { w: 0.7071067811865476 x: "
         "-0.7071067811865476 } }\n"
         "  flange_link: \"palm\"\n  tcp_offset { position_m { x: 0.1 } }\n"
         "  gripper { stroke_m: 0.08 }\n" +
         extra +
         "}\n"
         "fixture_pose { position_m { x: 0.3 y: 0.1 z: -0.2 } }\n";
}

class Loader : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("democap-workcell-loader-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Cell(const std::string& folder, const std::string& text) {
    fs::create_directories(dir_ / folder);
    std::ofstream(dir_ / folder / "workcell.textproto") << text;
    return dir_ / folder;
  }
  std::string Urdf() const { return (kModel / "kr5_sixx_r650.urdf").string(); }
  fs::path dir_;
};

TEST_F(Loader, GoodFolderLoadsTheRobotsKinematics) {
  auto cell = LoadWorkcellFolder(Cell("cell", CellText("c", Urdf())).string());
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  ASSERT_EQ((*cell)->robots.size(), 1u);
  EXPECT_EQ((*cell)->robots[0].dof(), 6);
  EXPECT_EQ((*cell)->robots[0].joint_names(),
            (std::vector<std::string>{"shoulder_yaw", "shoulder_pitch", "elbow_pitch", "elbow_roll",
                                      "wrist_pitch", "wrist_roll"}));
  EXPECT_TRUE((*cell)->T_cell_fixture.translation().isApprox(Eigen::Vector3d(0.3, 0.1, -0.2)));
  EXPECT_DOUBLE_EQ((*cell)->spec.control_cycle_s(), 0.004);
}

struct JointCase {
  const char* name;
  const char* extra;
  std::vector<std::string> error;  // the message starts with [0] and holds the rest
};

class LoaderJointChecks : public Loader, public ::testing::WithParamInterface<JointCase> {};

TEST_P(LoaderJointChecks, AreNamedByFileAndField) {
  auto cell = LoadWorkcellFolder(Cell("cell", CellText("c", Urdf(), GetParam().extra)).string());
  ASSERT_FALSE(cell.ok());
  EXPECT_EQ(cell.status().code(), Code::kInvalidArgument);
  const auto& e = GetParam().error;
  EXPECT_EQ(cell.status().message().rfind(e[0], 0), 0u) << cell.status().message();
  for (size_t i = 1; i < e.size(); ++i)
    EXPECT_NE(cell.status().message().find(e[i]), std::string::npos) << cell.status().message();
}

// home_rad is the kinematics' check (behind robots[0].urdf), the controller
// table the loader's.
INSTANTIATE_TEST_SUITE_P(
    EachKind, LoaderJointChecks,
    ::testing::Values(
        JointCase{"home_count",
                  "  home_rad: [0, 0, 0, 0, 0]\n",
                  {"cell/workcell.textproto: robots[0].urdf: ", "home_rad", "5"}},
        JointCase{"sign_count",
                  "  controller_sign: [1, 1, 1, 1, 1, 1, 1]\n",
                  {"cell/workcell.textproto: robots[0].controller_sign: 7 values for 6 joints"}},
        JointCase{"offset_count",
                  "  controller_offset_rad: [0, 0]\n",
                  {"cell/workcell.textproto: robots[0].controller_offset_rad: 2 values for 6 "
                   "joints"}},
        JointCase{"home_limit",
                  "  home_rad: [0, 2.5, 0, 0, 0, 0]\n",
                  {"cell/workcell.textproto: robots[0].urdf: ", "home_rad[1]", "shoulder_pitch"}}),
    [](const ::testing::TestParamInfo<JointCase>& p) { return std::string(p.param.name); });

TEST_F(Loader, KinematicsErrorsGoBehindTheUrdfField) {
  const std::string text = CellText("c", Urdf());
  auto cell = LoadWorkcellFolder(
      Cell("cell", std::regex_replace(text, std::regex("\"palm\""), "\"hand\"")).string());
  ASSERT_FALSE(cell.ok());
  EXPECT_EQ(cell.status().code(), Code::kInvalidArgument);
  EXPECT_EQ(cell.status().message().rfind("cell/workcell.textproto: robots[0].urdf: ", 0), 0u)
      << cell.status().message();
  EXPECT_NE(cell.status().message().find("hand"), std::string::npos) << cell.status().message();
}

TEST_F(Loader, UrdfWithAMissingMeshNamesIt) {
  // The URDF alone, without its meshes/ folder.
  const fs::path folder = Cell("cell", CellText("c", "kr5.urdf"));
  fs::copy_file(kModel / "kr5_sixx_r650.urdf", folder / "kr5.urdf");
  auto cell = LoadWorkcellFolder(folder.string());
  ASSERT_FALSE(cell.ok());
  EXPECT_EQ(cell.status().code(), Code::kNotFound) << cell.status().ToString();
  EXPECT_EQ(cell.status().message().rfind("cell/workcell.textproto: robots[0].urdf: ", 0), 0u)
      << cell.status().message();
  EXPECT_NE(cell.status().message().find(".STL"), std::string::npos) << cell.status().message();
}

TEST_F(Loader, CatalogOfFoldersNamesTheKnownOnesWhenOneIsMissing) {
  Cell("b", CellText("b-cell", Urdf()));
  Cell("a", CellText("a-cell", Urdf()));
  fs::create_directories(dir_ / "models");  // no workcell.textproto: not a workcell
  auto catalog = LoadWorkcells(dir_.string());
  ASSERT_TRUE(catalog.ok()) << catalog.status().ToString();
  EXPECT_EQ((*catalog)->Names(), "a-cell, b-cell");
  ASSERT_EQ((*catalog)->All().size(), 2u);
  EXPECT_TRUE((*catalog)->Find("b-cell").ok());
  auto missing = (*catalog)->Find("kr5");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Code::kNotFound);
  EXPECT_EQ(missing.status().message(), "workcell 'kr5' not found (workcells: a-cell, b-cell)");
}

TEST_F(Loader, CatalogRefusesTwoWorkcellsOfOneNameAndABadFolder) {
  Cell("a", CellText("same", Urdf()));
  Cell("b", CellText("same", Urdf()));
  auto twice = LoadWorkcells(dir_.string());
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.status().code(), Code::kAlreadyExists);
  EXPECT_NE(twice.status().message().find("workcell 'same' is defined twice"), std::string::npos);
  auto none = LoadWorkcells((dir_ / "nowhere").string());
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), Code::kNotFound);
  auto empty = LoadWorkcells("");
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ((*empty)->Names(), "none");
}

TEST(ShippedWorkcells, LoadAsTheServerLoadsThem) {
  auto catalog = LoadWorkcells((fs::path(DEMOCAP_SOURCE_DIR) / "server/workcells").string());
  ASSERT_TRUE(catalog.ok()) << catalog.status().ToString();
  auto kr5 = (*catalog)->Find("kr5-cell");
  ASSERT_TRUE(kr5.ok()) << kr5.status().ToString();
  ASSERT_EQ((*kr5)->robots.size(), 1u);
  EXPECT_EQ((*kr5)->robots[0].dof(), 6);
}

// At home every vertex of the KR5's link meshes lies at least 5 cm from the
// table (the box table_half_extents_m about the fixture frame's origin,
// shifted down so its top is at y = 0): the stand keeps the arm off it
// (89 mm at the placement the reach study chose, docs/robot.md "kr5-cell").
TEST(ShippedWorkcells, Kr5ClearsTheTableAtHome) {
  auto cell =
      LoadWorkcellFolder((fs::path(DEMOCAP_SOURCE_DIR) / "server/workcells/kr5-cell").string());
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  const RobotKinematics& kr5 = (*cell)->robots[0];
  const std::vector<Eigen::Isometry3d> poses = kr5.LinkPoses(kr5.home());
  const Eigen::Isometry3d T_fixture_cell = (*cell)->T_cell_fixture.inverse();
  const auto& h = (*cell)->spec.table_half_extents_m();
  const Eigen::Vector3d lo(-h.x(), -2 * h.y(), -h.z()), hi(h.x(), 0, h.z());
  double clearance = std::numeric_limits<double>::infinity();
  std::string closest;
  size_t vertices = 0;
  for (const LinkMesh& m : kr5.link_meshes()) {
    const auto at = std::find(kr5.link_names().begin(), kr5.link_names().end(), m.link);
    ASSERT_NE(at, kr5.link_names().end()) << m.link << " is not on the chain";
    const Eigen::Isometry3d T = T_fixture_cell * poses[at - kr5.link_names().begin()];
    for (const Eigen::Vector3d& v : m.mesh.vertices_m) {
      const Eigen::Vector3d p = T * v;
      const double d = (p - p.cwiseMax(lo).cwiseMin(hi)).norm();  // 0 inside
      if (d < clearance) {
        clearance = d;
        std::ostringstream o;
        o << m.link << " at (" << p.x() << ", " << p.y() << ", " << p.z() << ")";
        closest = o.str();
      }
      ++vertices;
    }
  }
  ASSERT_GT(vertices, 1000u);
  EXPECT_GE(clearance, 0.05) << closest;
  std::printf("kr5-cell at home: %.1f mm from the table, closest %s\n", clearance * 1e3,
              closest.c_str());
}

}  // namespace
}  // namespace democap::robot
