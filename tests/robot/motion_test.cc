// The stages under the compiler on their own: the grasp -> gripper rule,
// the fine-motion tracker (keys reached at samples, speed profile, error
// bounded), the joint-space gross move and the screwing choice.
#include <cmath>

#include <gtest/gtest.h>

#include "server/analysis/assembly_plan.h"
#include "server/robot/fine_motion.h"
#include "server/robot/gripper.h"
#include "server/robot/gross_motion.h"
#include "server/robot/screwing.h"
#include "tests/robot/robot_test_util.h"

namespace democap::robot {
namespace {

namespace v1 = democap::v1;

v1::GripperSpec Parallel(double stroke) {
  v1::GripperSpec g;
  g.set_kind(v1::GRIPPER_KIND_PARALLEL);
  g.set_stroke_m(stroke);
  return g;
}

void AddContact(v1::Grasp* g, v1::Finger f, const Eigen::Vector3d& p) {
  auto* c = g->add_contacts();
  c->set_finger(f);
  c->set_point_x_m(p.x());
  c->set_point_y_m(p.y());
  c->set_point_z_m(p.z());
}

TEST(Gripper, ClosesAlongThumbToFingerAndApproachesAlongThePalmNormal) {
  v1::Grasp g;
  g.set_part("peg");
  // Palm above the part, palm down: Leap basis y = -normal, so y up.
  Eigen::Isometry3d T_part_palm = Eigen::Isometry3d::Identity();
  T_part_palm.translation() = Eigen::Vector3d(0, 0.05, 0);
  *g.mutable_t_part_palm() = analysis::ToTransform4x4(T_part_palm);
  AddContact(&g, v1::FINGER_THUMB, Eigen::Vector3d(-0.02, 0.01, 0));
  AddContact(&g, v1::FINGER_INDEX, Eigen::Vector3d(0.019, 0.012, 0.001));
  AddContact(&g, v1::FINGER_MIDDLE, Eigen::Vector3d(0.021, 0.01, 0));  // the farthest
  auto r = GraspToGripper(g, Parallel(0.05), 3);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->width_m, 0.041, 1e-12);
  EXPECT_LT((r->T_part_tcp.translation() - Eigen::Vector3d(0.0005, 0.01, 0)).norm(), 1e-12);
  EXPECT_LT((r->T_part_tcp.linear().col(1) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((r->T_part_tcp.linear().col(2) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((T_part_palm * r->T_palm_tcp).translation().y(), 0.0100001);

  auto narrow = GraspToGripper(g, Parallel(0.03), 3);
  ASSERT_FALSE(narrow.ok());
  EXPECT_EQ(narrow.status().code(), Code::kFailedPrecondition);
  EXPECT_NE(narrow.status().message().find("step 3"), std::string::npos);
  EXPECT_NE(narrow.status().message().find("41 mm"), std::string::npos)
      << narrow.status().message();
  EXPECT_NE(narrow.status().message().find("30 mm"), std::string::npos)
      << narrow.status().message();

  v1::Grasp palm_only;
  AddContact(&palm_only, v1::FINGER_PALM, Eigen::Vector3d::Zero());
  EXPECT_EQ(GraspToGripper(palm_only, Parallel(0.05), 0).status().code(),
            Code::kFailedPrecondition);
}

class Motion : public ::testing::Test {
 protected:
  void SetUp() override {
    auto cell = testing::Kr5Cell();
    ASSERT_TRUE(cell.ok()) << cell.status().ToString();
    cell_ = std::make_unique<WorkcellModel>(std::move(*cell));
  }
  const RobotKinematics& robot() const { return cell_->robots[0]; }
  std::unique_ptr<WorkcellModel> cell_;
};

TEST_F(Motion, FineMotionReachesEveryWaypointAtASampleWithinTheProfile) {
  const Eigen::VectorXd q0 = robot().home();
  const Eigen::Isometry3d T0 = robot().Fk(q0);
  std::vector<Eigen::Isometry3d> way;
  for (int i = 1; i <= 6; ++i) {
    Eigen::Isometry3d T = T0;
    T.translation() += Eigen::Vector3d(0.02 * i, -0.01 * i, 0.013 * (i % 2));
    T.linear() =
        Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitY()).toRotationMatrix() * T0.linear();
    way.push_back(T);
  }
  FineMotionSettings s;
  auto tr = TrackToolPath(robot(), q0, way, s, "test");
  ASSERT_TRUE(tr.ok()) << tr.status().ToString();
  ASSERT_EQ(tr->waypoint_sample.size(), way.size());
  for (size_t i = 0; i < way.size(); ++i) {
    const Eigen::Isometry3d T = robot().Fk(tr->q[tr->waypoint_sample[i]]);
    EXPECT_LT((T.translation() - way[i].translation()).norm(), 1e-5) << i;
    EXPECT_LT(Eigen::AngleAxisd(T.linear().transpose() * way[i].linear()).angle(), 1e-4) << i;
  }
  double vmax = 0, vprev = 0, amax = 0;
  for (size_t k = 1; k < tr->q.size(); ++k) {
    const double v =
        (robot().Fk(tr->q[k]).translation() - robot().Fk(tr->q[k - 1]).translation()).norm() /
        s.cycle_s;
    vmax = std::max(vmax, v);
    if (k > 1) amax = std::max(amax, std::abs(v - vprev) / s.cycle_s);
    vprev = v;
  }
  EXPECT_LE(vmax, s.max_tool_speed_m_s * 1.001);
  EXPECT_GT(vmax, 0.9 * s.max_tool_speed_m_s);
  EXPECT_LT(tr->max_position_error_m, 2e-5);
  EXPECT_GT(tr->min_singular_value, s.singular_band);
}

TEST_F(Motion, DampingGrowsOnlyNearASingularity) {
  FineMotionSettings s;
  Eigen::Matrix<double, 6, 1> dx = Eigen::Matrix<double, 6, 1>::Zero();
  dx[0] = 1e-4;
  double smin = 0;
  const Eigen::VectorXd q = robot().home();
  const Eigen::VectorXd dq = DampedLeastSquaresStep(robot(), q, dx, s, &smin);
  EXPECT_GT(smin, s.singular_band);
  EXPECT_LT((robot().Jacobian(q) * dq - dx).norm(), 1e-12);  // undamped: exact
  Eigen::VectorXd straight = Eigen::VectorXd::Zero(6);
  straight[4] = 0;  // wrist_pitch 0: elbow_roll and wrist_roll axes line up
  DampedLeastSquaresStep(robot(), straight, dx, s, &smin);
  EXPECT_LT(smin, 1e-6);
}

TEST_F(Motion, GrossMoveKeepsJointAndToolLimitsAndEndsExactly) {
  const Eigen::VectorXd q0 = robot().home();
  Eigen::VectorXd q1 = q0;
  q1[0] += 1.0;
  q1[2] -= 0.5;
  GrossMotionSettings s;
  auto m = JointSpaceMove(robot(), q0, q1, s);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->front(), q0);
  EXPECT_EQ(m->back(), q1);
  for (size_t k = 1; k < m->size(); ++k) {
    const Eigen::VectorXd d = (*m)[k] - (*m)[k - 1];
    for (int j = 0; j < 6; ++j) {
      EXPECT_LE(std::abs(d[j]), robot().limits()[j].velocity * s.cycle_s);
    }
    EXPECT_LE((robot().Fk((*m)[k]).translation() - robot().Fk((*m)[k - 1]).translation()).norm(),
              s.max_tool_speed_m_s * s.cycle_s * 1.0001);
  }
}

TEST_F(Motion, ScrewByTheLastJointWhenItFitsElseTheSpindle) {
  const Eigen::VectorXd q = robot().home();
  const Eigen::Isometry3d T = robot().Fk(q);
  const Eigen::Vector3d axis = T.linear().col(2);  // the TCP's approach: wrist_roll's axis
  v1::GripperSpec g = Parallel(0.05);
  auto one = PlanScrew(robot(), q, axis, 0.9, 0.0007, g, 2);
  ASSERT_TRUE(one.ok()) << one.status().ToString();
  EXPECT_TRUE(one->by_last_joint);
  EXPECT_EQ(one->joint, "wrist_roll");
  EXPECT_NEAR((one->waypoints.back().translation() - T.translation()).norm(), 0.9 * 0.0007, 1e-12);
  FineMotionSettings s;
  auto tr = TrackToolPath(robot(), q, one->waypoints, s, "screw");
  ASSERT_TRUE(tr.ok()) << tr.status().ToString();
  const Eigen::VectorXd dq = tr->q.back() - q;
  EXPECT_NEAR(std::abs(dq[5]), 0.9 * 2 * M_PI, 1e-3);
  // The last joint turns; the others only carry the 0.63 mm advance.
  EXPECT_LT(dq.head<5>().cwiseAbs().maxCoeff(), 0.01);

  auto many = PlanScrew(robot(), q, axis, 11.4, 0.0007, g, 2);
  ASSERT_FALSE(many.ok());
  EXPECT_NE(many.status().message().find("wrist_roll"), std::string::npos)
      << many.status().message();
  EXPECT_NE(many.status().message().find("no spindle"), std::string::npos);
  g.set_spindle(true);
  auto spindle = PlanScrew(robot(), q, axis, 11.4, 0.0007, g, 2);
  ASSERT_TRUE(spindle.ok());
  EXPECT_FALSE(spindle->by_last_joint);
  EXPECT_NEAR(spindle->duration_s, 11.4 / kSpindleTurnsPerS, 1e-12);
}

}  // namespace
}  // namespace democap::robot
