// The chain the web preview poses links by (RobotKinematics::Segments, sent
// as RobotInfo.links): composing T_cell_base · Π T_parent_joint ·
// motion(axis, q) gives RobotKinematics::LinkPoses, the KDL forward
// kinematics, for the kr5-cell robot as the server loads it.
#include <gtest/gtest.h>

#include <random>

#include "server/robot/workcell_loader.h"

namespace democap::robot {
namespace {

TEST(RobotChain, SegmentsComposeToLinkPoses) {
  auto cell = LoadWorkcellFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-cell");
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  const RobotKinematics& kin = (*cell)->robots.at(0);
  const auto segments = kin.Segments();
  ASSERT_EQ(segments.size() + 1, kin.link_names().size());
  int movable = 0;
  for (size_t i = 0; i < segments.size(); ++i) {
    EXPECT_EQ(segments[i].link, kin.link_names()[i + 1]);
    if (segments[i].q_index >= 0) {
      EXPECT_EQ(segments[i].q_index, movable);
      EXPECT_EQ(segments[i].joint, kin.limits()[static_cast<size_t>(movable)].joint);
      EXPECT_NEAR(segments[i].axis.norm(), 1.0, 1e-15);
      ++movable;
    }
  }
  EXPECT_EQ(movable, kin.dof());
  std::mt19937 rng(5);
  double worst = 0;
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd q(kin.dof());
    for (int j = 0; j < kin.dof(); ++j) {
      const auto& lim = kin.limits()[static_cast<size_t>(j)];
      q[j] = std::uniform_real_distribution<double>(lim.lower, lim.upper)(rng);
    }
    const auto want = kin.LinkPoses(q);
    Eigen::Isometry3d T = kin.T_cell_base();
    EXPECT_LT((T.matrix() - want[0].matrix()).cwiseAbs().maxCoeff(), 1e-15);
    for (size_t i = 0; i < segments.size(); ++i) {
      const ChainSegment& s = segments[i];
      Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
      if (s.type == ChainSegment::Type::kRevolute)
        motion.linear() = Eigen::AngleAxisd(q[s.q_index], s.axis).toRotationMatrix();
      else if (s.type == ChainSegment::Type::kPrismatic)
        motion.translation() = s.axis * q[s.q_index];
      T = T * s.T_parent_joint * motion;
      worst = std::max(worst, (T.matrix() - want[i + 1].matrix()).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-12) << "largest difference from LinkPoses";
  std::printf("largest difference from LinkPoses over 50 configurations: %.3g\n", worst);
}

}  // namespace
}  // namespace democap::robot
