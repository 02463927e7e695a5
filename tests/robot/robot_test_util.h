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

// kr5-cell with its stand 3 cm higher (base_pose y 0.20), as kr5-obstacle
// stands: at kr5-cell's shipped height (0.17) the bicep reaches into the
// table's edge at the airplane's first approach point and the cassette's
// third departure, so the compile's collision-checked gross motion refuses
// them ("link \"bicep\" touches table"); 1 cm up the airplane clears, 3 cm
// up the cassette too. kr5-cell's stand is the reach work's (issue 13):
// when it moves clear, the compile tests go back to Kr5Cell().
inline Result<WorkcellModel> Kr5CellForGross() {
  Result<WorkcellModel> cell = Kr5Cell();
  if (!cell.ok()) return cell;
  democap::v1::RobotSpec& r = *cell->spec.mutable_robots(0);
  r.mutable_base_pose()->mutable_position_m()->set_y(0.20);
  auto k = RobotKinematics::Load(cell->folder + "/" + r.urdf(), r);
  if (!k.ok()) return k.status();
  cell->robots[0] = std::move(*k);
  return cell;
}

}  // namespace democap::robot::testing
