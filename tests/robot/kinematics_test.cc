// RobotKinematics on the KR5 sixx R650: FK against poses computed by hand
// from the URDF's joint origins, the Jacobian against finite differences of
// FK, IK round trips on seeded random configurations, joint limits, and the
// errors for a missing mesh and an unknown flange.
#include "server/robot/kinematics.h"

#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "tests/robot/robot_test_util.h"

namespace democap::robot {
namespace {

namespace fs = std::filesystem;

democap::v1::RobotSpec BareSpec() {
  democap::v1::RobotSpec spec;
  spec.set_name("kr5");
  spec.set_flange_link("palm");
  return spec;
}

RobotKinematics LoadOrDie(const democap::v1::RobotSpec& spec) {
  auto k = RobotKinematics::Load(testing::Kr5Urdf(), spec);
  EXPECT_TRUE(k.ok()) << k.status().ToString();
  if (!k.ok()) std::abort();
  return std::move(*k);
}

// The URDF's root -> base_link joint: (0, -0.5, 0), rpy (-1.57, 0, 0).
// The joint origins' sums, as the URDF writes them (its y: -0.0680006418...).
const double kX = 0.075 + 0.10599996023205 + 0.187000000000001 + 0.0519999999999999;
const double kY =
    0.0735 - 0.00549999999999999 - 0.0680006418263501 - 0.0289999999999998 + 0.0289999999999996;
const double kZ = 0.203 + 0.13 + 0.27 + 0.0900000000000001;
Eigen::Isometry3d RootToBase() {
  return Eigen::Translation3d(0, -0.5, 0) * Eigen::AngleAxisd(-1.57, Eigen::Vector3d::UnitX());
}

TEST(Kinematics, JointsAndLimitsFromTheUrdf) {
  RobotKinematics k = LoadOrDie(BareSpec());
  ASSERT_EQ(k.dof(), 6);
  EXPECT_EQ(k.joint_names(),
            (std::vector<std::string>{"shoulder_yaw", "shoulder_pitch", "elbow_pitch", "elbow_roll",
                                      "wrist_pitch", "wrist_roll"}));
  EXPECT_DOUBLE_EQ(k.limits()[1].lower, -1.745329252);
  EXPECT_DOUBLE_EQ(k.limits()[1].upper, 2.35619449);
  EXPECT_DOUBLE_EQ(k.limits()[5].velocity, 11.5191731);
  EXPECT_EQ(k.link_names().front(), "world");
  EXPECT_EQ(k.link_names().back(), "palm");
  EXPECT_EQ(k.link_meshes().size(), 7u);  // base_link .. palm
  for (const auto& m : k.link_meshes()) EXPECT_FALSE(m.mesh.triangles.empty()) << m.link;
}

TEST(Kinematics, ForwardKinematicsAtZeroMatchesTheJointOrigins) {
  RobotKinematics k = LoadOrDie(BareSpec());
  // Joint origins summed (all joint frames unrotated at q = 0): about
  // (0.42, 0, 0.693) in base_link.
  const Eigen::Isometry3d T = k.Fk(Eigen::VectorXd::Zero(6));
  const Eigen::Isometry3d expected = RootToBase() * Eigen::Translation3d(kX, kY, kZ);
  EXPECT_LT((T.translation() - expected.translation()).norm(), 1e-9);
  EXPECT_LT((T.linear() - expected.linear()).norm(), 1e-9);
}

TEST(Kinematics, ForwardKinematicsWithBaseTcpAndAJointTurned) {
  democap::v1::RobotSpec spec = BareSpec();
  spec.mutable_base_pose()->mutable_position_m()->set_x(1);
  spec.mutable_base_pose()->mutable_position_m()->set_z(2);
  spec.mutable_tcp_offset()->mutable_position_m()->set_x(0.1);
  RobotKinematics k = LoadOrDie(spec);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[0] = M_PI / 2;  // shoulder_yaw about base z at z = 0.203
  // Base frame: the rest of the arm (kX + TCP 0.1 along x, kY, kZ - 0.203
  // up) turned 90° about z: (-kY, kX + 0.1, kZ), tool x along base y.
  const Eigen::Isometry3d expected = Eigen::Translation3d(1, 0, 2) * RootToBase() *
                                     Eigen::Translation3d(-kY, kX + 0.1, kZ) *
                                     Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d T = k.Fk(q);
  EXPECT_LT((T.translation() - expected.translation()).norm(), 1e-9);
  EXPECT_LT((T.linear() - expected.linear()).norm(), 1e-9);
}

Eigen::VectorXd RandomQ(const RobotKinematics& k, std::mt19937& rng, double margin = 0) {
  Eigen::VectorXd q(k.dof());
  for (int i = 0; i < k.dof(); ++i) {
    const auto& l = k.limits()[i];
    q[i] = std::uniform_real_distribution<double>(l.lower + margin, l.upper - margin)(rng);
  }
  return q;
}

TEST(Kinematics, JacobianMatchesFiniteDifferencesOfFk) {
  auto cell = testing::Kr5Cell();
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  const RobotKinematics& k = cell->robots[0];
  std::mt19937 rng(7);
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = RandomQ(k, rng);
    const auto J = k.Jacobian(q);
    for (int i = 0; i < 6; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Isometry3d Tp = k.Fk(qp), Tm = k.Fk(qm);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      const Eigen::AngleAxisd aa(Tp.linear() * Tm.linear().transpose());
      const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * h);
      EXPECT_LT((J.col(i).head<3>() - v).norm(), 1e-6) << "trial " << trial << " joint " << i;
      EXPECT_LT((J.col(i).tail<3>() - w).norm(), 1e-6) << "trial " << trial << " joint " << i;
    }
  }
}

TEST(Kinematics, IkRoundTripOnRandomReachablePoses) {
  auto cell = testing::Kr5Cell();
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  const RobotKinematics& k = cell->robots[0];
  std::mt19937 rng(11);
  IkOptions o;
  o.time_budget_s = 0.05;  // generous: the bench measures the time
  int solved = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Isometry3d target = k.Fk(RandomQ(k, rng));
    o.seed = trial;
    auto q = k.Ik(target, k.home(), o);
    if (!q.ok()) continue;
    ++solved;
    EXPECT_TRUE(k.WithinLimits(*q)) << trial;
    const Eigen::Isometry3d T = k.Fk(*q);
    EXPECT_LT((T.translation() - target.translation()).norm(), 1e-6) << trial;
    EXPECT_LT(Eigen::AngleAxisd(T.linear().transpose() * target.linear()).angle(), 1e-6) << trial;
  }
  EXPECT_GE(solved, 199);
}

TEST(Kinematics, IkFromANearbySeedStaysNear) {
  auto cell = testing::Kr5Cell();
  ASSERT_TRUE(cell.ok());
  const RobotKinematics& k = cell->robots[0];
  const Eigen::VectorXd q0 = k.home();
  Eigen::VectorXd q1 = q0;
  q1[0] += 0.05;
  q1[4] -= 0.05;
  auto q = k.Ik(k.Fk(q1), q0);
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_LT((*q - q1).norm(), 1e-5);
}

TEST(Kinematics, UnreachablePoseNamesTheResidual) {
  auto cell = testing::Kr5Cell();
  ASSERT_TRUE(cell.ok());
  const RobotKinematics& k = cell->robots[0];
  Eigen::Isometry3d far = k.Fk(k.home());
  far.translation() += Eigen::Vector3d(0, 0, 2.0);
  IkOptions o;
  o.time_budget_s = 0.002;
  auto q = k.Ik(far, k.home(), o);
  ASSERT_FALSE(q.ok());
  EXPECT_EQ(q.status().code(), Code::kFailedPrecondition);
  EXPECT_NE(q.status().message().find("best residual"), std::string::npos) << q.status().message();
}

TEST(Kinematics, WithinLimitsNamesTheBounds) {
  RobotKinematics k = LoadOrDie(BareSpec());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  EXPECT_TRUE(k.WithinLimits(q));
  q[1] = 2.4;  // shoulder_pitch upper 2.356
  EXPECT_FALSE(k.WithinLimits(q));
  EXPECT_TRUE(k.WithinLimits(q, 0.05));
}

TEST(Kinematics, MissingMeshIsAnErrorNamingIt) {
  const fs::path dir = fs::path(DEMOCAP_BINARY_DIR) / "tests/robot/kr5_missing_mesh";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path src = fs::path(testing::Kr5Urdf()).parent_path();
  fs::copy(src, dir, fs::copy_options::recursive);
  fs::remove(dir / "meshes/wrist.STL");
  auto k = RobotKinematics::Load((dir / "kr5_sixx_r650.urdf").string(), BareSpec());
  ASSERT_FALSE(k.ok());
  EXPECT_EQ(k.status().code(), Code::kNotFound);
  EXPECT_NE(k.status().message().find("wrist.STL"), std::string::npos) << k.status().message();
  EXPECT_NE(k.status().message().find("link \"wrist\""), std::string::npos) << k.status().message();
}

TEST(Kinematics, UnknownFlangeAndBadQuaternionAreErrors) {
  democap::v1::RobotSpec spec = BareSpec();
  spec.set_flange_link("tool0");
  auto k = RobotKinematics::Load(testing::Kr5Urdf(), spec);
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.status().message().find("tool0"), std::string::npos);
  spec = BareSpec();
  spec.mutable_tcp_offset()->mutable_orientation()->set_w(2);
  k = RobotKinematics::Load(testing::Kr5Urdf(), spec);
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.status().message().find("tcp_offset"), std::string::npos);
  EXPECT_EQ(RobotKinematics::Load("/nonexistent.urdf", spec).status().code(), Code::kNotFound);
}

}  // namespace
}  // namespace democap::robot
