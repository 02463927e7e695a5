// CompileRobotProgram on a real plan: the airplane demonstrated by the
// scripted hand in-process (tests/scene/airplane_script.h), compiled for
// kr5-cell. FK of the trajectory passes through every key location; limits,
// tool speed, gripper and screw instructions, segment cover; an unreachable
// key and a too narrow gripper are refused with the step named.
#include "server/robot/compile.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <google/protobuf/text_format.h>

#include <gtest/gtest.h>

#include "democap/v1/assembly_spec.pb.h"
#include "server/core/transforms.h"
#include "server/robot/gripper.h"
#include "tests/robot/robot_test_plan.h"
#include "tests/robot/robot_test_util.h"

namespace democap::robot {
namespace {

namespace v1 = democap::v1;
using analysis::FromTransform4x4;

constexpr double kTickS = 0.02;

class CompileAirplane : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    capture_ = new testing::ScriptedCapture(
        testing::Capture("airplane", {"bu_bl", "wt_bu", "c_wt", "bolt"}));
    auto cell = testing::Kr5Cell();
    ASSERT_TRUE(cell.ok()) << cell.status().ToString();
    cell_ = new WorkcellModel(std::move(*cell));
  }
  static void TearDownTestSuite() {
    delete capture_;
    delete cell_;
  }
  Eigen::VectorXd Q(const v1::TrajectorySample& s) {
    Eigen::VectorXd q(s.position_size());
    for (int j = 0; j < q.size(); ++j) q[j] = s.position(j);
    return q;
  }
  static testing::ScriptedCapture* capture_;
  static WorkcellModel* cell_;
};
testing::ScriptedCapture* CompileAirplane::capture_ = nullptr;
WorkcellModel* CompileAirplane::cell_ = nullptr;

double AngleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

// The tick of a threaded step's kit pose, from its APPROACH segment's note
// ("... kit pose of tick K: ..."); -1 when the note has none.
int64_t KitTickOf(const v1::RobotTrack& track, int step) {
  for (const auto& seg : track.segments()) {
    if (seg.step() != step || seg.kind() != v1::SEGMENT_KIND_APPROACH) continue;
    const auto at = seg.note().find("kit pose of tick ");
    if (at == std::string::npos) return -1;
    return std::stoll(seg.note().substr(at + std::string("kit pose of tick ").size()));
  }
  return -1;
}

TEST_F(CompileAirplane, TrajectoryPassesThroughEveryKeyWithinLimits) {
  const v1::AssemblyPlan& plan = capture_->plan;
  ASSERT_EQ(plan.steps_size(), 4);
  const auto poses = capture_->PartPoses();
  auto program = CompileRobotProgram(plan, *cell_, poses, capture_->meshes, {});
  ASSERT_TRUE(program.ok()) << program.status().ToString();
  ASSERT_EQ(program->robots_size(), 1);
  const v1::RobotTrack& track = program->robots(0);
  const RobotKinematics& robot = cell_->robots[0];
  const double dt = 0.004;
  EXPECT_DOUBLE_EQ(program->control_cycle_s(), dt);
  ASSERT_EQ(track.joint_names_size(), 6);
  ASSERT_GT(track.samples_size(), 100);

  // Every sample within the URDF's position and velocity limits, no jump
  // beyond velocity × cycle, the TCP never faster than the cell's 0.25 m/s.
  double max_tool_speed = 0;
  for (int k = 0; k < track.samples_size(); ++k) {
    const auto& s = track.samples(k);
    EXPECT_NEAR(s.t_s(), k * dt, 1e-9);
    const Eigen::VectorXd q = Q(s);
    for (int j = 0; j < 6; ++j) {
      const JointLimit& l = robot.limits()[j];
      ASSERT_GE(q[j], l.lower) << l.joint << " sample " << k;
      ASSERT_LE(q[j], l.upper) << l.joint << " sample " << k;
      ASSERT_LE(std::abs(s.velocity(j)), l.velocity) << l.joint << " sample " << k;
      if (k > 0) {
        ASSERT_LE(std::abs(q[j] - Q(track.samples(k - 1))[j]), l.velocity * dt)
            << l.joint << " sample " << k;
      }
    }
    if (k > 0) {
      const double v =
          (robot.Fk(q).translation() - robot.Fk(Q(track.samples(k - 1))).translation()).norm() / dt;
      max_tool_speed = std::max(max_tool_speed, v);
    }
  }
  EXPECT_LE(max_tool_speed, 0.25 * 1.001);
  EXPECT_GT(max_tool_speed, 0.2);  // the profile does reach its speed

  // Segments cover every sample, in order.
  ASSERT_GT(track.segments_size(), 0);
  EXPECT_EQ(track.segments(0).first_sample(), 0);
  for (int i = 1; i < track.segments_size(); ++i) {
    EXPECT_EQ(track.segments(i).first_sample(), track.segments(i - 1).last_sample() + 1) << i;
  }
  EXPECT_EQ(track.segments().rbegin()->last_sample(), track.samples_size() - 1);

  // FK passes through every key (0.1 mm, 0.1°).
  int keys_checked = 0, fine_segments = 0;
  for (const auto& seg : track.segments()) {
    if (seg.kind() == v1::SEGMENT_KIND_GROSS) {
      EXPECT_TRUE(seg.collision_checked());
      EXPECT_EQ(seg.note().rfind("gross, collision-checked (C-space, FCL)", 0), 0u) << seg.note();
      EXPECT_NE(seg.note().find("edges every 0.020 rad"), std::string::npos) << seg.note();
    }
    if (seg.fine_motion() < 0) continue;
    ++fine_segments;
    const auto& step = plan.steps(seg.step());
    // A threaded step is the robot's own straight lines, its keys not
    // followed (ThreadedStepIsTheRobotsOwnMotion below).
    if (step.screws_size() > 0) {
      for (int64_t k : seg.key_samples()) EXPECT_EQ(k, -1);
      continue;
    }
    const auto& fm = step.fine(seg.fine_motion());
    auto g = GraspToGripper(step.grasp(), cell_->spec.robots(0).gripper(), step.index());
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    ASSERT_EQ(seg.key_samples_size(), fm.keys_size());
    for (int k = 0; k < fm.keys_size(); ++k) {
      if (seg.key_samples(k) < 0) continue;
      const int64_t tick =
          fm.reference_fixed() ? fm.reference_tick() : std::llround(fm.keys(k).t_s() / kTickS);
      auto T_ref = poses(fm.reference_part(), tick);
      ASSERT_TRUE(T_ref.ok());
      const Eigen::Isometry3d want =
          testing::CorrectedKey(cell_->T_cell_fixture * *T_ref *
                                    FromTransform4x4(fm.keys(k).t_ref_palm()) * g->T_palm_tcp,
                                seg, k);
      const Eigen::Isometry3d got = robot.Fk(Q(track.samples(seg.key_samples(k))));
      EXPECT_LT((got.translation() - want.translation()).norm(), 1e-4)
          << "step " << seg.step() << " fine " << seg.fine_motion() << " key " << k;
      EXPECT_LT(AngleBetween(got, want), 0.1 * M_PI / 180)
          << "step " << seg.step() << " fine " << seg.fine_motion() << " key " << k;
      ++keys_checked;
    }
    // Starts at the approach point, ends at the departure point.
    auto via = [&](const v1::ViaPoint& v) {
      auto T = poses(v.reference_part(), v.reference_tick());
      EXPECT_TRUE(T.ok());
      return cell_->T_cell_fixture * *T * FromTransform4x4(v.t_part_palm()) * g->T_palm_tcp;
    };
    const Eigen::Isometry3d start = robot.Fk(Q(track.samples(seg.first_sample() - 1)));
    const Eigen::Isometry3d end = robot.Fk(Q(track.samples(seg.last_sample())));
    const int f = seg.fine_motion();
    if (f == 0 || (f == 2 && seg.kind() == v1::SEGMENT_KIND_FINE && fm.keys(0).t_s() >= 0 &&
                   seg.key_samples(0) >= 0)) {
      const Eigen::Isometry3d a = via(f == 0 ? step.approach_a() : step.approach_b());
      EXPECT_LT((start.translation() - a.translation()).norm(), 1e-4) << "step " << seg.step();
      EXPECT_LT(AngleBetween(start, a), 0.1 * M_PI / 180) << "step " << seg.step();
    }
    if (f == 1 || f == 3) {
      const Eigen::Isometry3d d = via(f == 1 ? step.depart_a() : step.depart_assembly());
      EXPECT_LT((end.translation() - d.translation()).norm(), 1e-4) << "step " << seg.step();
      EXPECT_LT(AngleBetween(end, d), 0.1 * M_PI / 180) << "step " << seg.step();
    }
  }
  EXPECT_GE(fine_segments, 16);
  EXPECT_GT(keys_checked, 40);

  // Gripper close at each grasp and open at each release, in order; the
  // bolt's screwing with its turns and pitch.
  std::vector<std::pair<v1::InstructionKind, int>> gripper;
  int64_t last_sample = -1;
  bool screw_instruction = false;
  for (const auto& in : track.instructions()) {
    EXPECT_GE(in.sample(), last_sample);
    last_sample = in.sample();
    EXPECT_NEAR(in.t_s(), in.sample() * dt, 1e-9);
    if (in.kind() == v1::INSTRUCTION_KIND_SCREW) {
      screw_instruction = true;
      EXPECT_EQ(in.part(), "bolt");
      EXPECT_DOUBLE_EQ(in.turns(), plan.steps(3).screws(0).turns());
      EXPECT_DOUBLE_EQ(in.pitch_m(), plan.steps(3).screws(0).pitch_m());
      continue;
    }
    gripper.push_back({in.kind(), in.step()});
  }
  std::vector<std::pair<v1::InstructionKind, int>> want;
  for (int s = 0; s < 4; ++s) {
    want.push_back({v1::INSTRUCTION_KIND_GRIPPER_CLOSE, s});
    want.push_back({v1::INSTRUCTION_KIND_GRIPPER_OPEN, s});
  }
  EXPECT_EQ(gripper, want);
  EXPECT_TRUE(screw_instruction);
  int screw_segments = 0;
  for (const auto& seg : track.segments()) {
    if (seg.kind() != v1::SEGMENT_KIND_SCREW) continue;
    ++screw_segments;
    EXPECT_EQ(seg.step(), 3);
    EXPECT_DOUBLE_EQ(seg.screw_turns(), plan.steps(3).screws(0).turns());
    EXPECT_DOUBLE_EQ(seg.screw_pitch_m(), plan.steps(3).screws(0).pitch_m());
  }
  EXPECT_EQ(screw_segments, 1);
  EXPECT_NEAR(std::abs(plan.steps(3).screws(0).pitch_m()), 0.0007, 1e-4);

  EXPECT_LT(program->tracking().max_position_error_m(), 1e-4);
  EXPECT_LT(program->tracking().max_orientation_error_deg(), 0.1);
  EXPECT_GT(program->tracking().rms_position_error_m(), 0);
  // Starts and ends at home.
  EXPECT_LT((Q(track.samples(0)) - robot.home()).norm(), 1e-12);
  EXPECT_LT((Q(*track.samples().rbegin()) - robot.home()).norm(), 1e-12);
}

// The assembling motion ends at the mate's CAD pose (docs/robot.md "The
// mate's CAD pose"): the moving part, carried as the gripper closed on it,
// lies at the end of each pinch step's FINE segment at its catalog
// b_in_a relative to the mating part (0.1 mm, 0.1°), where the plan's own
// last key would have left it millimetres off; the bolt at the end of its
// SCREW segment is printed. The stored frame of the release
// holds the mated relative pose the compile reads: the catalog's b_in_a
// (to the frames' float precision).
TEST_F(CompileAirplane, AssemblingMotionEndsAtTheMatesCadPose) {
  const v1::AssemblyPlan& plan = capture_->plan;
  const auto poses = capture_->PartPoses();
  auto program = CompileRobotProgram(plan, *cell_, poses, capture_->meshes, {});
  ASSERT_TRUE(program.ok()) << program.status().ToString();
  const v1::RobotTrack& track = program->robots(0);
  const RobotKinematics& robot = cell_->robots[0];
  v1::AssemblySpec spec;
  {
    std::ifstream in(std::string(DEMOCAP_SOURCE_DIR) +
                     "/server/catalog/airplane/assembly.textproto");
    std::stringstream text;
    text << in.rdbuf();
    ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(text.str(), &spec));
  }
  const auto world = [&](const std::string& part, int64_t tick) {
    auto T = poses(part, tick);
    EXPECT_TRUE(T.ok()) << T.status().ToString();
    return Eigen::Isometry3d(cell_->T_cell_fixture * (T.ok() ? *T : Eigen::Isometry3d::Identity()));
  };
  int pinch = 0, threaded = 0;
  for (const v1::PlanStepRecord& step : plan.steps()) {
    const v1::MateSpec* mate = nullptr;
    for (const auto& m : spec.mates())
      if (m.name() == step.mate()) mate = &m;
    ASSERT_NE(mate, nullptr) << step.mate();
    const Eigen::Isometry3d b_in_a = core::ToEigen(mate->b_in_a());
    // The stored mated pose is the catalog's.
    const Eigen::Isometry3d stored = world(mate->part_a(), step.release_tick()).inverse() *
                                     world(mate->part_b(), step.release_tick());
    if (mate->kind() != v1::MateSpec::KIND_THREADED) {  // a bolt ends turned about its axis
      EXPECT_LT((stored.translation() - b_in_a.translation()).norm(), 1e-6) << step.mate();
      EXPECT_LT(AngleBetween(stored, b_in_a), 1e-5) << step.mate();  // frames hold floats
    }
    // The part as the gripper holds it.
    int64_t close = -1;
    for (const auto& in : track.instructions())
      if (in.step() == step.index() && in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE)
        close = in.sample();
    ASSERT_GE(close, 0);
    // A threaded part: from its kit pose; after the insertion the snap
    // seats it in the grip (compile_threaded.cc): as at the screwing's start.
    const bool threaded_step = step.screws_size() > 0;
    const Eigen::Isometry3d T_tcp_part =
        robot.Fk(Q(track.samples(static_cast<int>(close)))).inverse() *
        world(step.moving_part(),
              threaded_step ? KitTickOf(track, step.index()) : step.grasp().tick());
    Eigen::Isometry3d T_tcp_seated = T_tcp_part;
    for (const auto& seg : track.segments())
      if (threaded_step && seg.step() == step.index() && seg.kind() == v1::SEGMENT_KIND_FINE)
        T_tcp_seated = robot.Fk(Q(track.samples(static_cast<int>(seg.last_sample())))).inverse() *
                       world(step.moving_part(), step.screws(0).start_tick());
    const bool moving_is_b = step.moving_part() == mate->part_b();
    const auto miss = [&](const Eigen::Isometry3d& moving, const Eigen::Isometry3d& mating) {
      const Eigen::Isometry3d rel =
          moving_is_b ? mating.inverse() * moving : moving.inverse() * mating;
      return std::pair{(rel.translation() - b_in_a.translation()).norm(),
                       AngleBetween(rel, b_in_a)};
    };
    const Eigen::Isometry3d mating = world(step.mating_part(), step.assembled_tick() - 1);
    for (const auto& seg : track.segments()) {
      if (seg.step() != step.index()) continue;
      const Eigen::Isometry3d carried =
          robot.Fk(Q(track.samples(static_cast<int>(seg.last_sample())))) * T_tcp_part;
      if (mate->kind() != v1::MateSpec::KIND_THREADED && seg.kind() == v1::SEGMENT_KIND_FINE) {
        const auto [d, a] = miss(carried, mating);
        EXPECT_LT(d, 1e-4) << step.mate();
        EXPECT_LT(a, 0.1 * M_PI / 180) << step.mate();
        // Uncorrected, the plan's last key: the correction's size.
        const auto& fm = step.fine(2);
        const auto& last = fm.keys(fm.keys_size() - 1);
        auto g = GraspToGripper(step.grasp(), cell_->spec.robots(0).gripper(), step.index());
        ASSERT_TRUE(g.ok());
        const Eigen::Isometry3d key =
            world(fm.reference_part(), std::llround(last.t_s() / kTickS)) *
            FromTransform4x4(last.t_ref_palm()) * g->T_palm_tcp;
        const auto [d0, a0] = miss(key * T_tcp_part, mating);
        const auto& c = seg.mate_correction().position_m();
        std::printf(
            "%s: the plan's last key leaves the part %.2f mm / %.2f deg off, the program %.4f mm / "
            "%.4f deg (correction %.2f mm)\n",
            step.mate().c_str(), d0 * 1e3, a0 * 180 / M_PI, d * 1e3, a * 180 / M_PI,
            Eigen::Vector3d(c.x(), c.y(), c.z()).norm() * 1e3);
        ++pinch;
      }
      if (mate->kind() == v1::MateSpec::KIND_THREADED && seg.kind() == v1::SEGMENT_KIND_SCREW) {
        const Eigen::Isometry3d seated =
            robot.Fk(Q(track.samples(static_cast<int>(seg.last_sample())))) * T_tcp_seated;
        const auto [d, a] = miss(seated, world(step.mating_part(), step.screws(0).start_tick()));
        std::printf("%s: seated %.4f mm / %.4f deg off its CAD pose after the screwing\n",
                    step.mate().c_str(), d * 1e3, a * 180 / M_PI);
        EXPECT_LT(d, 1e-4) << step.mate();  // the robot's own motion (compile_threaded.cc)
        EXPECT_LT(a, 0.1 * M_PI / 180) << step.mate();
        ++threaded;
      }
    }
  }
  EXPECT_EQ(pinch, 3);
  EXPECT_EQ(threaded, 1);
}

// A threaded step is the robot's own motion (docs/robot.md "Threaded
// steps"), not the demonstrator's hand (which drove the bolt with a
// screwdriver): gross to a pre-grasp pose, straight in along the TCP's
// approach axis, close, straight up, gross to the screw axis, straight in
// along it until the carried bolt is at its entry pose (the stored pose at
// the screwing's start), the spindle while the arm advances pitch × turns,
// open, straight back out along the axis. Every straight segment's TCP
// stays on its line (0.1 mm) with a constant orientation (0.1 deg).
TEST_F(CompileAirplane, ThreadedStepIsTheRobotsOwnMotion) {
  const v1::AssemblyPlan& plan = capture_->plan;
  const auto poses = capture_->PartPoses();
  auto program = CompileRobotProgram(plan, *cell_, poses, capture_->meshes, {});
  ASSERT_TRUE(program.ok()) << program.status().ToString();
  const v1::RobotTrack& track = program->robots(0);
  const RobotKinematics& robot = cell_->robots[0];
  const v1::PlanStepRecord& step = plan.steps(3);
  ASSERT_EQ(step.screws_size(), 1);
  const auto& op = step.screws(0);
  auto Ta = poses(step.part_a(), op.start_tick());
  ASSERT_TRUE(Ta.ok());
  const Eigen::Vector3d axis = (cell_->T_cell_fixture.linear() * Ta->linear() *
                                Eigen::Vector3d(op.axis_x(), op.axis_y(), op.axis_z()))
                                   .normalized();
  const auto tcp = [&](int64_t k) { return robot.Fk(Q(track.samples(static_cast<int>(k)))); };
  std::vector<const v1::ProgramSegment*> segs;
  for (const auto& seg : track.segments())
    if (seg.step() == 3) segs.push_back(&seg);
  std::vector<v1::SegmentKind> kinds,
      want{v1::SEGMENT_KIND_GROSS, v1::SEGMENT_KIND_APPROACH, v1::SEGMENT_KIND_DEPART,
           v1::SEGMENT_KIND_GROSS, v1::SEGMENT_KIND_FINE,     v1::SEGMENT_KIND_SCREW,
           v1::SEGMENT_KIND_DEPART};
  for (const auto* s : segs) kinds.push_back(s->kind());
  ASSERT_EQ(kinds, want);
  // The direction and length of a straight segment, after checking it is one.
  const auto straight = [&](const v1::ProgramSegment& s) {
    const Eigen::Isometry3d a = tcp(s.first_sample() - 1), b = tcp(s.last_sample());
    const Eigen::Vector3d d = (b.translation() - a.translation()).normalized();
    double off = 0, turn = 0;
    for (int64_t k = s.first_sample(); k <= s.last_sample(); ++k) {
      const Eigen::Isometry3d T = tcp(k);
      const Eigen::Vector3d v = T.translation() - a.translation();
      off = std::max(off, (v - v.dot(d) * d).norm());
      turn = std::max(turn, AngleBetween(T, a));
    }
    EXPECT_LT(off, 1e-4) << v1::SegmentKind_Name(s.kind());
    EXPECT_LT(turn, 0.1 * M_PI / 180) << v1::SegmentKind_Name(s.kind());
    return std::pair{d, (b.translation() - a.translation()).norm()};
  };
  const Eigen::Isometry3d grasp = tcp(segs[1]->last_sample());
  auto [d_in, l_in] = straight(*segs[1]);
  EXPECT_GT(d_in.dot(grasp.linear().col(2)), std::cos(M_PI / 180));  // along its approach axis
  EXPECT_NEAR(l_in, 0.05, 1e-4);
  EXPECT_EQ(segs[1]->note().rfind("threaded step, the robot's own motion", 0), 0u);
  auto [d_up, l_up] = straight(*segs[2]);
  EXPECT_GT(d_up.y(), std::cos(M_PI / 180));  // straight up
  EXPECT_NEAR(l_up, 0.05, 1e-4);
  auto [d_ins, l_ins] = straight(*segs[4]);
  EXPECT_GT(d_ins.dot(axis), std::cos(M_PI / 180));  // in along the screw axis
  // The carried bolt (as the gripper closed on it at its kit pose) ends
  // the insertion at its entry pose: no lead for the snap (the run's
  // gripper keeps its hold across it, docs/robot-run.md "The gripper").
  const int64_t kit_tick = KitTickOf(track, 3);
  ASSERT_GE(kit_tick, 0) << segs[1]->note();
  const Eigen::Isometry3d T_tcp_bolt =
      grasp.inverse() * cell_->T_cell_fixture * *poses(step.moving_part(), kit_tick);
  const Eigen::Isometry3d entry =
      cell_->T_cell_fixture * *poses(step.moving_part(), op.start_tick());
  const Eigen::Isometry3d carried = tcp(segs[4]->last_sample()) * T_tcp_bolt;
  EXPECT_LT((carried.translation() - entry.translation()).norm(), 1e-4);
  EXPECT_LT(AngleBetween(carried, entry), 0.1 * M_PI / 180);
  auto [d_screw, l_screw] = straight(*segs[5]);
  EXPECT_GT(d_screw.dot(axis), std::cos(M_PI / 180));
  EXPECT_NEAR(l_screw, std::abs(op.turns()) * op.pitch_m(), 1e-4);
  auto [d_out, l_out] = straight(*segs[6]);
  EXPECT_GT(-d_out.dot(axis), std::cos(M_PI / 180));  // back out along the axis
  EXPECT_NEAR(l_out, 0.05, 1e-4);
  // The gripper closes at the grasp and opens after the screwing.
  int64_t close = -1, open = -1;
  for (const auto& in : track.instructions()) {
    if (in.step() != 3) continue;
    if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE) close = in.sample();
    if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_OPEN) open = in.sample();
  }
  EXPECT_EQ(close, segs[1]->last_sample());
  EXPECT_EQ(open, segs[5]->last_sample());
  std::printf("bolt: %s\n", segs[1]->note().c_str());
}

TEST_F(CompileAirplane, KeyOutOfReachNamesTheStepAndKey) {
  v1::AssemblyPlan plan = capture_->plan;
  ASSERT_EQ(plan.steps_size(), 4);
  auto* fm = plan.mutable_steps(1)->mutable_fine(2);
  ASSERT_GT(fm->keys_size(), 3);
  auto* m = fm->mutable_keys(3)->mutable_t_ref_palm();
  m->set_m(11, m->m(11) + 0.5);  // 0.5 m along z, away from the robot's base
  m->set_m(7, m->m(7) + 0.5);    // and up
  auto program = CompileRobotProgram(plan, *cell_, capture_->PartPoses(), capture_->meshes, {});
  ASSERT_FALSE(program.ok());
  EXPECT_EQ(program.status().code(), Code::kFailedPrecondition);
  const std::string& msg = program.status().message();
  EXPECT_NE(msg.find("step 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("PLAN_STEP_ASSEMBLE"), std::string::npos) << msg;
  EXPECT_NE(msg.find("key 3 of"), std::string::npos) << msg;
  EXPECT_NE(msg.find("out of reach"), std::string::npos) << msg;
  EXPECT_NE(msg.find("best residual"), std::string::npos) << msg;
}

TEST_F(CompileAirplane, GraspWiderThanTheStrokeNamesBothWidths) {
  WorkcellModel narrow = *cell_;
  narrow.spec.mutable_robots(0)->mutable_gripper()->set_stroke_m(0.001);
  auto program =
      CompileRobotProgram(capture_->plan, narrow, capture_->PartPoses(), capture_->meshes, {});
  ASSERT_FALSE(program.ok());
  EXPECT_EQ(program.status().code(), Code::kFailedPrecondition);
  EXPECT_NE(program.status().message().find("step 0"), std::string::npos)
      << program.status().message();
  EXPECT_NE(program.status().message().find("stroke 1 mm"), std::string::npos)
      << program.status().message();
}

}  // namespace
}  // namespace democap::robot

namespace democap::robot {
namespace {

// The cassette as far as the scripted hand assembles it (it does not drive
// the screws: that needs the screwdriver, tests/synthetic): both locks, the
// release and the top shell. Its plan compiles for the same cell.
TEST(CompileCassette, LocksReleaseAndTopCompile) {
  const auto capture = testing::Capture("cassette", {"lock_l", "lock_r", "release", "top_bottom"});
  ASSERT_EQ(capture.plan.steps_size(), 4);
  auto cell = testing::Kr5Cell();
  ASSERT_TRUE(cell.ok()) << cell.status().ToString();
  auto program = CompileRobotProgram(capture.plan, *cell, capture.PartPoses(), capture.meshes, {});
  ASSERT_TRUE(program.ok()) << program.status().ToString();
  int closes = 0, opens = 0;
  for (const auto& in : program->robots(0).instructions()) {
    closes += in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE;
    opens += in.kind() == v1::INSTRUCTION_KIND_GRIPPER_OPEN;
  }
  EXPECT_EQ(closes, 4);
  EXPECT_EQ(opens, 4);
  EXPECT_LT(program->tracking().max_position_error_m(), 1e-4);
}

}  // namespace
}  // namespace democap::robot
