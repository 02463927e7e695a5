// Test-only: the kr5-cell workcell as a WorkcellModel, parsed here (the
// loader with its validation is server/robot/workcell_loader.h).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include "democap/v1/robot_program.pb.h"
#include "server/core/transforms.h"
#include "server/robot/workcell_model.h"

namespace democap::robot::testing {

// The set point of key k of a fine segment: the plan's key TCP `T` moved by
// the segment's mate correction times the key's weight (robot_program.proto
// ProgramSegment.mate_correction), as the compile moves it.
inline Eigen::Isometry3d CorrectedKey(const Eigen::Isometry3d& T,
                                      const democap::v1::ProgramSegment& seg, int k) {
  if (k >= seg.key_correction_weight_size()) return T;
  const double w = seg.key_correction_weight(k);
  const auto& c = seg.mate_correction();
  Eigen::Isometry3d out = T;
  out.translation() +=
      w * Eigen::Vector3d(c.position_m().x(), c.position_m().y(), c.position_m().z());
  const Eigen::Quaterniond dq(c.orientation().w(), c.orientation().x(), c.orientation().y(),
                              c.orientation().z());
  out.linear() = Eigen::Quaterniond::Identity().slerp(w, dq).toRotationMatrix() * T.linear();
  return out;
}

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
