// Test-only: the kr5-cell workcell as a WorkcellModel, parsed here (the
// loader with its validation is server/robot/workcell_loader.h).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include "server/core/transforms.h"
#include "server/robot/workcell_model.h"

namespace democap::robot::testing {

inline std::string Kr5Urdf() {
  return std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/models/kr5/kr5_sixx_r650.urdf";
}

inline std::string Kr5CellFolder() {
  return std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-cell";
}

// The cell's spec, or an empty one (and a test failure) when it does not parse.
inline democap::v1::WorkcellSpec Kr5CellSpec() {
  std::ifstream in(Kr5CellFolder() + "/workcell.textproto");
  std::stringstream text;
  text << in.rdbuf();
  democap::v1::WorkcellSpec spec;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text.str(), &spec));
  return spec;
}

inline Result<WorkcellModel> Kr5Cell() {
  WorkcellModel cell;
  cell.spec = Kr5CellSpec();
  cell.folder = Kr5CellFolder();
  for (const auto& r : cell.spec.robots()) {
    auto k = RobotKinematics::Load(cell.folder + "/" + r.urdf(), r);
    if (!k.ok()) return k.status();
    cell.robots.push_back(std::move(*k));
  }
  cell.T_cell_fixture = core::ToEigen(cell.spec.fixture_pose());
  return cell;
}

}  // namespace democap::robot::testing
