#include "server/analysis/assembly_plan.h"

#include <cmath>
#include <map>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

namespace democap::analysis {
namespace {

namespace v1 = democap::v1;
using Eigen::Isometry3d;
using Eigen::Vector3d;

Isometry3d Pose(const Vector3d& p, double angle_y) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_y, Vector3d::UnitY()).toRotationMatrix();
  T.translation() = p;
  return T;
}

void Set(const Isometry3d& T, v1::Pose* out) {
  const Eigen::Quaterniond q(T.rotation());
  out->mutable_orientation()->set_w(q.w());
  out->mutable_orientation()->set_x(q.x());
  out->mutable_orientation()->set_y(q.y());
  out->mutable_orientation()->set_z(q.z());
  out->mutable_position_m()->set_x(T.translation().x());
  out->mutable_position_m()->set_y(T.translation().y());
  out->mutable_position_m()->set_z(T.translation().z());
}

Isometry3d Get(const v1::Pose& p) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.orientation().w(), p.orientation().x(), p.orientation().y(),
                                  p.orientation().z())
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Vector3d(p.position_m().x(), p.position_m().y(), p.position_m().z());
  return T;
}

Isometry3d Lerp(const Isometry3d& a, const Isometry3d& b, double u) {
  Isometry3d T = Isometry3d::Identity();
  T.translation() = (1 - u) * a.translation() + u * b.translation();
  T.linear() = Eigen::Quaterniond(a.rotation())
                   .slerp(u, Eigen::Quaterniond(b.rotation()))
                   .toRotationMatrix();
  return T;
}

Isometry3d Up(const Isometry3d& T, double dy) {
  Isometry3d out = T;
  out.translation().y() += dy;
  return out;
}

// A scripted session: the right hand picks parts up and assembles them onto "base".
class Script {
 public:
  Script() {
    parts_["base"] = {Pose({0, 0, 0}, 0.5), "base", false};
    parts_["peg"] = {Pose({0.25, 0.02, 0.1}, 0.8), "peg", false};
    parts_["cap"] = {Pose({-0.2, 0.02, 0.15}, -0.4), "cap", false};
    palm_ = Pose({0.5, 0.4, 0.3}, 0.0);
  }

  // Grasp offset of the palm in a part's frame: above it, palm facing down.
  static Isometry3d PartPalm() {
    Isometry3d T = Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(M_PI, Vector3d::UnitX()).toRotationMatrix();
    T.translation() = Vector3d(0.005, 0.03, -0.002);
    return T;
  }

  void Operate(const std::string& part, const Isometry3d& final_part, const std::string& mate) {
    const Isometry3d grasp = parts_[part].T * PartPalm();
    const Isometry3d final_palm = final_part * PartPalm();
    const Isometry3d p0 = palm_;
    Move(p0, Up(grasp, 0.03), 1.0);
    Move(Up(grasp, 0.03), grasp, 0.5);
    Move(grasp, grasp, 0.3);
    Event(v1::EVENT_KIND_GRASP, part, "", "");
    parts_[part].held = true;
    Move(grasp, grasp, 0.2);
    Move(grasp, Up(grasp, 0.10), 0.5);
    Move(Up(grasp, 0.10), Up(final_palm, 0.10), 1.5);
    Move(Up(final_palm, 0.10), final_palm, 1.0, 0.004);
    Event(v1::EVENT_KIND_ASSEMBLED, part, "base", mate);
    parts_[part].body = "base";
    Move(final_palm, final_palm, 0.3);
    Event(v1::EVENT_KIND_RELEASE, part, "", "");
    parts_[part].held = false;
    Move(final_palm, Up(final_palm, 0.2), 1.0);
  }

  std::vector<v1::Frame> frames;
  std::vector<v1::Event> events;

 private:
  struct Part {
    Isometry3d T;
    std::string body;
    bool held;
  };

  void Event(v1::EventKind kind, const std::string& part, const std::string& other,
             const std::string& mate) {
    v1::Event e;
    e.set_tick(frames.back().tick());
    e.set_kind(kind);
    e.set_hand(v1::HAND_SIDE_RIGHT);
    e.set_part(part);
    e.set_other_part(other);
    e.set_mate(mate);
    *frames.back().add_events() = e;
    events.push_back(e);
  }

  // Moves the palm from a to b over duration_s, with an optional lateral wiggle (1.5 Hz).
  void Move(const Isometry3d& a, const Isometry3d& b, double duration_s, double wiggle_m = 0) {
    const int n = static_cast<int>(std::lround(duration_s / 0.02));
    for (int k = 1; k <= n; ++k) {
      const double u = static_cast<double>(k) / n;
      const double t = 0.02 * k;
      Isometry3d palm = Lerp(a, b, u);
      palm.translation().x() += wiggle_m * std::sin(2 * M_PI * 1.5 * t) * std::sin(M_PI * u);
      Tick(palm);
    }
  }

  void Tick(const Isometry3d& palm) {
    for (auto& [name, p] : parts_) {
      if (p.held) p.T = palm * PartPalm().inverse();
    }
    palm_ = palm;
    v1::Frame f;
    f.set_tick(static_cast<int64_t>(frames.size()));
    f.set_time_us(f.tick() * 20000);
    auto* hs = f.add_hands();
    auto* h = hs->mutable_hand();
    h->set_side(v1::HAND_SIDE_RIGHT);
    v1::Pose pp;
    Set(palm, &pp);
    *h->mutable_palm_position_m() = pp.position_m();
    *h->mutable_palm_orientation() = pp.orientation();
    for (int d = 0; d < 5; ++d) {
      auto* digit = h->add_digits();
      for (int b = 0; b < 4; ++b) {
        auto* bone = digit->add_bones();
        const Vector3d tip = palm * Vector3d(0.02 * (d - 2), -0.03, -0.02 * (b + 1));
        bone->mutable_next_joint_m()->set_x(tip.x());
        bone->mutable_next_joint_m()->set_y(tip.y());
        bone->mutable_next_joint_m()->set_z(tip.z());
      }
    }
    for (const auto& [name, p] : parts_) {
      const bool touching = (palm.translation() - (p.T * PartPalm()).translation()).norm() < 1e-6;
      if (touching && name != "base") {
        for (v1::Finger finger : {v1::FINGER_THUMB, v1::FINGER_INDEX, v1::FINGER_PALM}) {
          auto* c = hs->add_contacts();
          c->set_finger(finger);
          c->add_parts(name);
        }
      }
      auto* ps = f.add_parts();
      ps->set_instance(name);
      Set(p.T, ps->mutable_pose());
      ps->set_body(p.body);
      ps->set_grasped_by(p.held ? v1::GRASP_HOLDER_RIGHT : v1::GRASP_HOLDER_NONE);
    }
    frames.push_back(f);
  }

  std::map<std::string, Part> parts_;
  Isometry3d palm_;
};

const v1::Frame& FrameAt(const std::vector<v1::Frame>& frames, int64_t tick) {
  return frames.at(static_cast<size_t>(tick));
}

Isometry3d StoredPart(const std::vector<v1::Frame>& frames, int64_t tick, const std::string& part) {
  for (const auto& p : FrameAt(frames, tick).parts()) {
    if (p.instance() == part) return Get(p.pose());
  }
  ADD_FAILURE() << "no part " << part;
  return Isometry3d::Identity();
}

Isometry3d StoredPalm(const std::vector<v1::Frame>& frames, int64_t tick) {
  const auto& h = FrameAt(frames, tick).hands(0).hand();
  v1::Pose p;
  *p.mutable_position_m() = h.palm_position_m();
  *p.mutable_orientation() = h.palm_orientation();
  return Get(p);
}

class AssemblyPlanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const Isometry3d base = Pose({0, 0, 0}, 0.5);
    script_.Operate("peg", base * Pose({0.03, 0.05, 0}, 0.0), "peg_in_base");
    script_.Operate("cap", base * Pose({-0.03, 0.06, 0.01}, 1.0), "cap_on_base");
    auto r = BuildAssemblyPlan("s1", "toy", script_.frames, script_.events);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    plan_ = *r;
  }
  Script script_;
  v1::AssemblyPlan plan_;
};

TEST_F(AssemblyPlanTest, SequenceEqualsAssembledEventsInOrder) {
  std::vector<std::string> assembled;
  for (const auto& e : script_.events) {
    if (e.kind() == v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
  }
  ASSERT_EQ(plan_.steps_size(), 2);
  for (int i = 0; i < plan_.steps_size(); ++i) {
    EXPECT_EQ(plan_.steps(i).mate(), assembled[static_cast<size_t>(i)]);
    EXPECT_EQ(plan_.steps(i).index(), i);
    EXPECT_EQ(plan_.steps(i).hand(), v1::HAND_SIDE_RIGHT);
    EXPECT_EQ(plan_.steps(i).mating_part(), "base");
  }
  EXPECT_EQ(plan_.steps(0).moving_part(), "peg");
  EXPECT_EQ(plan_.steps(1).moving_part(), "cap");
  // The second mate joins the cap to base+peg.
  ASSERT_EQ(plan_.steps(1).fixed_parts_size(), 2);
  EXPECT_EQ(plan_.settings().cutoff_hz(), 10.0);
  EXPECT_EQ(plan_.session_id(), "s1");
}

TEST_F(AssemblyPlanTest, ViaPointsGiveBackTheRecordedPalm) {
  for (const auto& step : plan_.steps()) {
    for (const v1::ViaPoint* v :
         {&step.approach_a(), &step.depart_a(), &step.approach_b(), &step.depart_assembly()}) {
      const Isometry3d got = StoredPart(script_.frames, v->reference_tick(), v->reference_part()) *
                             FromTransform4x4(v->t_part_palm());
      const Isometry3d want = StoredPalm(script_.frames, v->tick());
      EXPECT_LT((got.matrix() - want.matrix()).cwiseAbs().maxCoeff(), 1e-6)
          << step.mate() << " tick " << v->tick();
    }
    // Grasp: palm in the part's frame, applied to the stored part, is the palm.
    const auto& g = step.grasp();
    const Isometry3d got =
        StoredPart(script_.frames, g.tick(), g.part()) * FromTransform4x4(g.t_part_palm());
    EXPECT_LT((got.matrix() - StoredPalm(script_.frames, g.tick()).matrix()).cwiseAbs().maxCoeff(),
              1e-6);
    EXPECT_TRUE(FromTransform4x4(g.t_part_palm()).isApprox(Script::PartPalm(), 1e-9));
  }
}

TEST_F(AssemblyPlanTest, ContactPointsRoundTripToRecordedPositions) {
  for (const auto& step : plan_.steps()) {
    const auto& g = step.grasp();
    ASSERT_EQ(g.contacts_size(), 3) << step.mate();
    const auto& hand = FrameAt(script_.frames, g.contacts_tick()).hands(0).hand();
    const Isometry3d T_world_part = StoredPart(script_.frames, g.contacts_tick(), g.part());
    for (const auto& c : g.contacts()) {
      const Vector3d world = T_world_part * Vector3d(c.point_x_m(), c.point_y_m(), c.point_z_m());
      const v1::Vec3& rec =
          c.finger() == v1::FINGER_PALM
              ? hand.palm_position_m()
              : hand.digits(static_cast<int>(c.finger())).bones(v1::BONE_DISTAL).next_joint_m();
      EXPECT_LT((world - Vector3d(rec.x(), rec.y(), rec.z())).norm(), 1e-9) << c.finger();
    }
  }
}

TEST_F(AssemblyPlanTest, SegmentsAndFineMotion) {
  for (const auto& step : plan_.steps()) {
    ASSERT_EQ(step.segments_size(), 6);
    const auto& assemble = step.segments(4);
    EXPECT_EQ(assemble.step(), v1::PLAN_STEP_ASSEMBLE);
    EXPECT_TRUE(assemble.fine());
    // Insertion of 10 cm over 1 s ending at ASSEMBLED; fine from 5 cm out.
    EXPECT_NEAR(static_cast<double>(step.assembled_tick() - assemble.start_tick()), 25, 2);
    EXPECT_EQ(assemble.end_tick(), step.release_tick());
    EXPECT_FALSE(step.segments(0).fine());
    EXPECT_FALSE(step.segments(3).fine());
    // Gross motions keep only start and goal; the carry's goal is the approach point to B.
    EXPECT_EQ(step.gross_approach_a_to_b().goal_tick(), step.approach_b().tick());
    ASSERT_EQ(step.fine_size(), 4);
    const v1::FineMotion& fm = step.fine(2);
    EXPECT_EQ(fm.step(), v1::PLAN_STEP_ASSEMBLE);
    EXPECT_EQ(fm.reference_part(), "base");
    ASSERT_GE(fm.keys_size(), 11);
    EXPECT_DOUBLE_EQ(fm.keys(0).arc_length_fraction(), 0.0);
    EXPECT_DOUBLE_EQ(fm.keys(fm.keys_size() - 1).arc_length_fraction(), 1.0);
    // The filter keeps the ends: last key is the mated palm in the base frame.
    const Isometry3d want = StoredPart(script_.frames, fm.end_tick(), "base").inverse() *
                            StoredPalm(script_.frames, fm.end_tick());
    const Isometry3d got = FromTransform4x4(fm.keys(fm.keys_size() - 1).t_ref_palm());
    EXPECT_LT((got.matrix() - want.matrix()).cwiseAbs().maxCoeff(), 1e-6);
    // Insertion speed about 0.1 m/s down in the middle of the descent.
    double max_speed = 0;
    for (const auto& k : fm.keys())
      max_speed = std::max(max_speed, std::hypot(k.vx_m_s(), k.vy_m_s(), k.vz_m_s()));
    EXPECT_NEAR(max_speed, 0.1, 0.04);
  }
}

TEST_F(AssemblyPlanTest, ContactsGoOntoTheMeshAndSamplesOnRequest) {
  // The peg as a 2 cm cube; each scripted finger a chain of 4 bones ending
  // at its recorded tip (palm at the origin of the chain: see Script::Tick).
  PartMesh cube;
  for (int i = 0; i < 8; ++i)
    cube.vertices_m.emplace_back(i & 1 ? 0.01 : -0.01, i & 2 ? 0.01 : -0.01, i & 4 ? 0.01 : -0.01);
  cube.indices = {0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3, 0, 4, 5, 0, 5, 1,
                  2, 3, 7, 2, 7, 6, 0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5};
  PlanOptions o;
  o.include_samples = true;
  PlanModel model;
  model.part_meshes["peg"] = cube;
  auto r = BuildAssemblyPlan("s1", "toy", script_.frames, script_.events, o, model);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& g = r->steps(0).grasp();
  ASSERT_EQ(g.contacts_size(), 3);
  for (const auto& c : g.contacts()) {
    EXPECT_TRUE(c.on_mesh()) << c.finger();
    const Vector3d p(c.point_x_m(), c.point_y_m(), c.point_z_m());
    EXPECT_NEAR(p.cwiseAbs().maxCoeff(), 0.01, 1e-9) << "on a face of the cube";
    EXPECT_LE(p.cwiseAbs().maxCoeff(), 0.01 + 1e-9);
  }
  // The cap has no mesh: finger tips as before.
  for (const auto& c : r->steps(1).grasp().contacts()) EXPECT_FALSE(c.on_mesh());
  for (const auto& fm : r->steps(0).fine()) {
    EXPECT_EQ(fm.raw_size(), fm.end_tick() - fm.start_tick() + 1);
    EXPECT_EQ(fm.filtered_size(), fm.raw_size());
    // The filter keeps the ends (to the rounding of its zero padding).
    for (int k : {0, fm.raw_size() - 1}) {
      EXPECT_LT((FromTransform4x4(fm.raw(k).t_ref_palm()).translation() -
                 FromTransform4x4(fm.filtered(k).t_ref_palm()).translation())
                    .norm(),
                1e-6);
    }
  }
  EXPECT_EQ(plan_.steps(0).fine(2).raw_size(), 0);
}

TEST_F(AssemblyPlanTest, StepsNameTheAndOrNodeTheyReached) {
  EXPECT_FALSE(plan_.steps(0).has_and_or_node());  // no graph given
  auto graph = assembly::AndOrGraph::Build(
      {"base", "peg", "cap"}, {{"peg_in_base", "base", "peg"}, {"cap_on_base", "base", "cap"}}, {});
  ASSERT_TRUE(graph.ok()) << graph.status().ToString();
  PlanModel model;
  model.graph = &*graph;
  auto r = BuildAssemblyPlan("s1", "toy", script_.frames, script_.events, {}, model);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->steps_size(), 2);
  const auto& s0 = r->steps(0);
  ASSERT_TRUE(s0.has_and_or_node() && s0.has_and_or_step());
  EXPECT_EQ(s0.and_or_node(), graph->FindNode({"base", "peg"}));
  EXPECT_EQ(s0.and_or_step(), graph->FindStep({"peg"}, {"base"}));
  EXPECT_EQ(graph->step(s0.and_or_step()).result, s0.and_or_node());
  const auto& s1 = r->steps(1);
  EXPECT_EQ(s1.and_or_node(), 0);  // the whole assembly
  EXPECT_EQ(s1.and_or_step(), graph->FindStep({"cap"}, {"base", "peg"}));
  EXPECT_NE(s0.and_or_step(), s1.and_or_step());
}

TEST_F(AssemblyPlanTest, JsonRoundTrip) {
  auto json = PlanToJson(plan_);
  ASSERT_TRUE(json.ok());
  EXPECT_NE(json->find("\"peg_in_base\""), std::string::npos);
  auto back = PlanFromJson(*json);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::ApproximatelyEquals(*back, plan_));
  EXPECT_FALSE(PlanFromJson("{ not json").ok());
}

TEST(AssemblyPlan, EventsFromFramesAndBadInput) {
  Script s;
  s.Operate("peg", Pose({0.03, 0.05, 0}, 0.5), "peg_in_base");
  auto r = BuildAssemblyPlan("s", "toy", s.frames, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->steps_size(), 1);
  EXPECT_FALSE(BuildAssemblyPlan("s", "toy", {}, {}).ok());
  auto swapped = s.frames;
  std::swap(swapped[3], swapped[4]);
  EXPECT_FALSE(BuildAssemblyPlan("s", "toy", swapped, {}).ok());
  PlanOptions crossed;
  crossed.keys.min_spacing_fraction = 0.2;  // above the 0.10 maximum: no keys would come out
  EXPECT_EQ(BuildAssemblyPlan("s", "toy", s.frames, {}, crossed).status().code(),
            Code::kInvalidArgument);
}

}  // namespace
}  // namespace democap::analysis
