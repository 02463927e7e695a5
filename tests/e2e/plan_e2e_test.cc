// The assembly plan of a synthetic airplane capture made through the real
// server on loopback (issue 6, "What must be true"): the plan's sequence is
// the session's ASSEMBLED events in order; each grasp's contact points lie
// on the part's surface within the collider radius, at a finger that touches
// there; approach and departure transforms applied to the stored part poses
// give back the recorded palm poses to 1e-6.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "clients/synthetic/demonstrator.h"
#include "tests/e2e/e2e_util.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;
using Eigen::Isometry3d;
using Eigen::Vector3d;

// The airplane's colliders use the default sphere radius (its
// assembly.textproto sets none; ColliderSpec: 0 means 2 mm).
constexpr double kColliderRadiusM = 0.002;

Vector3d V(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

Isometry3d Iso(const v1::Vec3& p, const v1::Quat& q) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  T.translation() = V(p);
  return T;
}

Isometry3d M(const v1::Transform4x4& m) {
  Isometry3d T = Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m.m(4 * r + c);
  return T;
}

// Distance from p to triangle abc, by its plane when p projects inside it,
// else by the nearest edge (written here independently of the analysis).
double PointTriangleDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                             const Vector3d& c) {
  auto segment = [&](const Vector3d& u, const Vector3d& v) {
    const Vector3d e = v - u;
    const double l2 = e.squaredNorm();
    const double t = l2 > 0 ? std::clamp((p - u).dot(e) / l2, 0.0, 1.0) : 0.0;
    return (u + t * e - p).norm();
  };
  const Vector3d n = (b - a).cross(c - a);
  if (n.squaredNorm() > 1e-24) {
    const Vector3d q = p - n.dot(p - a) / n.squaredNorm() * n;
    const bool inside = (b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
                        (a - c).cross(q - c).dot(n) >= 0;
    if (inside) return (p - q).norm();
  }
  return std::min({segment(a, b), segment(b, c), segment(c, a)});
}

double PointSegmentDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d e = b - a;
  const double l2 = e.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(e) / l2, 0.0, 1.0) : 0.0;
  return (a + t * e - p).norm();
}

class PlanOfSyntheticCapture : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
};

TEST_F(PlanOfSyntheticCapture, SequenceContactsAndViaPointsMatchTheRecording) {
  v1::Session s;
  {
    v1::CreateSessionRequest req;
    req.set_assembly("airplane");
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.tremor_m = 0.0005;
  o.seed = 7;
  o.step_timeout_s = 10;
  auto run = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  EndSession(s.id());
  const auto frames = Frames(s.id());
  ASSERT_FALSE(frames.empty());
  std::map<int64_t, const v1::Frame*> at;
  for (const auto& f : frames) at[f.tick()] = &f;
  auto frame = [&](int64_t tick) -> const v1::Frame& {
    auto it = at.find(tick);
    EXPECT_NE(it, at.end()) << "no frame at tick " << tick;
    return it == at.end() ? frames.front() : *it->second;
  };
  auto part_pose = [&](int64_t tick, const std::string& part) {
    for (const auto& p : frame(tick).parts())
      if (p.instance() == part) return Iso(p.pose().position_m(), p.pose().orientation());
    ADD_FAILURE() << "no part " << part << " at tick " << tick;
    return Isometry3d::Identity();
  };
  auto hand = [&](int64_t tick, v1::HandSide side) -> const v1::Hand* {
    for (const auto& h : frame(tick).hands())
      if (h.hand().side() == side) return &h.hand();
    return nullptr;
  };

  v1::GetEventsRequest er;
  er.set_session_id(s.id());
  v1::GetEventsResponse events;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->GetEvents(&ctx, er, &events).ok());
  }
  std::vector<std::pair<std::string, int64_t>> assembled;
  for (const auto& e : events.events())
    if (e.kind() == v1::EVENT_KIND_ASSEMBLED) assembled.emplace_back(e.mate(), e.tick());
  // The demonstrator completes the three pinch mates, then the bolt.
  ASSERT_EQ(assembled.size(), 4u);
  EXPECT_EQ(assembled[0].first, "bu_bl");
  EXPECT_EQ(assembled[1].first, "wt_bu");
  EXPECT_EQ(assembled[2].first, "c_wt");
  EXPECT_EQ(assembled[3].first, "bolt");

  v1::Assembly airplane;
  {
    v1::GetAssemblyRequest req;
    req.set_name("airplane");
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->GetAssembly(&ctx, req, &airplane).ok());
  }
  std::map<std::string, const v1::PartClass*> class_of;
  for (const auto& inst : airplane.instances())
    for (const auto& cls : airplane.classes())
      if (cls.name() == inst.part_class()) class_of[inst.name()] = &cls;
  auto mesh_distance = [&](const std::string& part, const Vector3d& p) {
    const v1::PartClass* cls = class_of.at(part);
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k + 2 < cls->indices_size(); k += 3)
      best = std::min(
          best, PointTriangleDistance(p, V(cls->vertices_m(static_cast<int>(cls->indices(k)))),
                                      V(cls->vertices_m(static_cast<int>(cls->indices(k + 1)))),
                                      V(cls->vertices_m(static_cast<int>(cls->indices(k + 2))))));
    return best;
  };

  v1::ExtractPlanRequest pr;
  pr.set_session_id(s.id());
  v1::AssemblyPlan plan;
  {
    grpc::ClientContext ctx;
    auto st = archive_->ExtractPlan(&ctx, pr, &plan);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }

  // Sequence: one step per ASSEMBLED event, in order.
  ASSERT_EQ(static_cast<size_t>(plan.steps_size()), assembled.size());
  for (size_t i = 0; i < assembled.size(); ++i) {
    EXPECT_EQ(plan.steps(static_cast<int>(i)).mate(), assembled[i].first);
    EXPECT_EQ(plan.steps(static_cast<int>(i)).assembled_tick(), assembled[i].second);
  }

  // The bolt's screwing, measured from the stored poses in the body's
  // frame: down its hole axis (the body lower's −y), the thread's turns
  // (TL / pitch = 8 / 0.7 = 11.43, positive: a right-hand thread), the pitch.
  for (const auto& step : plan.steps()) {
    if (step.mate() != "bolt") {
      EXPECT_EQ(step.screws_size(), 0) << step.mate();
      continue;
    }
    ASSERT_EQ(step.screws_size(), 1);
    const auto& sc = step.screws(0);
    EXPECT_GT(-sc.axis_y(), 0.999) << "advance along the hole axis, into the hole";
    EXPECT_NEAR(sc.turns(), 0.008 / 0.0007, 0.02 * 0.008 / 0.0007);
    EXPECT_NEAR(sc.pitch_m(), 0.0007, 0.0007 * 0.02);
    EXPECT_NEAR(sc.advance_m(), 0.008, 1e-9);
    EXPECT_LT(sc.start_tick(), sc.end_tick());
  }

  // Each step names the And/Or node it made and the AND step that joined
  // its two sub-assemblies (GetAssembly's and_or_graph_json).
  const auto graph = nlohmann::json::parse(airplane.and_or_graph_json());
  auto node_parts = [&](int id) {
    std::set<std::string> out;
    for (const auto& n : graph.at("nodes"))
      if (n.at("id").get<int>() == id)
        for (const auto& p : n.at("parts")) out.insert(p.get<std::string>());
    return out;
  };
  auto set_of = [](const google::protobuf::RepeatedPtrField<std::string>& v) {
    return std::set<std::string>(v.begin(), v.end());
  };
  for (const auto& step : plan.steps()) {
    SCOPED_TRACE(step.mate());
    ASSERT_TRUE(step.has_and_or_node() && step.has_and_or_step());
    std::set<std::string> made = set_of(step.moving_parts());
    for (const auto& p : step.fixed_parts()) made.insert(p);
    EXPECT_EQ(node_parts(step.and_or_node()), made);
    bool found = false;
    for (const auto& st : graph.at("steps")) {
      if (st.at("id").get<int>() != step.and_or_step()) continue;
      found = true;
      EXPECT_EQ(st.at("result").get<int>(), step.and_or_node());
      const std::set<std::set<std::string>> children{node_parts(st.at("children")[0].get<int>()),
                                                     node_parts(st.at("children")[1].get<int>())};
      EXPECT_EQ(children, (std::set<std::set<std::string>>{set_of(step.moving_parts()),
                                                           set_of(step.fixed_parts())}));
    }
    EXPECT_TRUE(found);
  }

  for (const auto& step : plan.steps()) {
    SCOPED_TRACE(step.mate());
    // Contacts: the thumb and an opposing finger (the grasp rule), each on
    // the part's mesh within the collider radius, and at the finger: its
    // bones' capsules (as the scene builds them) come within the touch
    // tolerance of the point in the recorded frame.
    const auto& g = step.grasp();
    ASSERT_GE(g.contacts_size(), 2);
    bool thumb = false, opposing = false;
    const v1::Hand* h = hand(g.contacts_tick(), step.hand());
    ASSERT_NE(h, nullptr);
    const Isometry3d T_world_part = part_pose(g.contacts_tick(), g.part());
    for (const auto& c : g.contacts()) {
      SCOPED_TRACE(v1::Finger_Name(c.finger()));
      thumb |= c.finger() == v1::FINGER_THUMB;
      opposing |= c.finger() != v1::FINGER_THUMB && c.finger() != v1::FINGER_PALM;
      const Vector3d p(c.point_x_m(), c.point_y_m(), c.point_z_m());
      EXPECT_TRUE(c.on_mesh());
      EXPECT_LE(mesh_distance(g.part(), p), kColliderRadiusM + 1e-6);
      ASSERT_NE(c.finger(), v1::FINGER_PALM);  // the pinch keeps the palm off the part
      const auto& digit = h->digits(static_cast<int>(c.finger()));
      double gap = std::numeric_limits<double>::infinity();
      int bone_at = -1;
      for (int b = 0; b < digit.bones_size(); ++b) {
        const auto& bone = digit.bones(b);
        const double r = std::max(0.004, bone.width_m() / 2);
        const double d =
            PointSegmentDistance(T_world_part * p, V(bone.prev_joint_m()), V(bone.next_joint_m())) -
            r;
        if (d < gap) {
          gap = d;
          bone_at = b;
        }
      }
      EXPECT_NEAR(c.gap_m(), gap, 1e-6);
      // The scene reports a touch when a capsule comes within 1 mm of a
      // collider sphere, which lies inside the mesh: the finger reaches the
      // surface there (gap ≤ 1 mm); it may also press into it (gap < 0).
      EXPECT_LE(gap, 0.001 + 1e-6) << "the finger does not reach its contact point";
      // The finger tip's centre, which the plan gave before, lies a finger
      // radius off the surface: not a point on the part.
      const Vector3d tip = T_world_part.inverse() * V(digit.bones(v1::BONE_DISTAL).next_joint_m());
      std::fprintf(stderr,
                   "  %s %s: contact %.2f mm off the mesh, gap %.2f mm at bone %d; tip centre "
                   "%.2f mm off\n",
                   step.mate().c_str(), v1::Finger_Name(c.finger()).c_str(),
                   1e3 * mesh_distance(g.part(), p), 1e3 * c.gap_m(), bone_at,
                   1e3 * mesh_distance(g.part(), tip));
    }
    EXPECT_TRUE(thumb && opposing);

    // The grasp and the via points, applied to the stored part poses, give
    // back the recorded palm.
    auto palm = [&](int64_t tick) {
      const v1::Hand* hh = hand(tick, step.hand());
      EXPECT_NE(hh, nullptr) << "tick " << tick;
      return hh ? Iso(hh->palm_position_m(), hh->palm_orientation()) : Isometry3d::Identity();
    };
    const Isometry3d grasp_palm = part_pose(g.tick(), g.part()) * M(g.t_part_palm());
    EXPECT_LT((grasp_palm.matrix() - palm(g.tick()).matrix()).cwiseAbs().maxCoeff(), 1e-6);
    for (const v1::ViaPoint* v :
         {&step.approach_a(), &step.depart_a(), &step.approach_b(), &step.depart_assembly()}) {
      const Isometry3d got =
          part_pose(v->reference_tick(), v->reference_part()) * M(v->t_part_palm());
      EXPECT_LT((got.matrix() - palm(v->tick()).matrix()).cwiseAbs().maxCoeff(), 1e-6)
          << "tick " << v->tick();
    }
    EXPECT_EQ(step.approach_a().reference_part(), step.moving_part());
    EXPECT_EQ(step.approach_b().reference_part(), step.mating_part());
    // The via points are where the segments meet.
    ASSERT_EQ(step.segments_size(), 6);
    EXPECT_EQ(step.approach_a().tick(), step.segments(1).start_tick());
    EXPECT_EQ(step.depart_a().tick(), step.segments(2).end_tick());
    EXPECT_EQ(step.approach_b().tick(), step.segments(4).start_tick());
    EXPECT_EQ(step.depart_assembly().tick(), step.segments(5).end_tick());
  }

  // Options: the settings used are in the plan; samples on request; bad
  // values are refused with the field named.
  pr.set_straight_turn_deg(20);
  pr.set_include_samples(true);
  v1::AssemblyPlan with_samples;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->ExtractPlan(&ctx, pr, &with_samples).ok());
  }
  EXPECT_DOUBLE_EQ(with_samples.settings().straight_turn_deg(), 20);
  EXPECT_EQ(plan.steps(0).fine(0).raw_size(), 0);
  for (const auto& fm : with_samples.steps(0).fine()) {
    EXPECT_EQ(fm.raw_size(), fm.end_tick() - fm.start_tick() + 1);
    EXPECT_EQ(fm.filtered_size(), fm.raw_size());
  }
  for (auto [field, set] :
       {std::pair{"straight_turn_deg",
                  +[](v1::ExtractPlanRequest* r) { r->set_straight_turn_deg(200); }},
        std::pair{"min", +[](v1::ExtractPlanRequest* r) { r->set_min_key_spacing(0.5); }}}) {
    v1::ExtractPlanRequest bad;
    bad.set_session_id(s.id());
    set(&bad);
    v1::AssemblyPlan unused;
    grpc::ClientContext ctx;
    const auto st = archive_->ExtractPlan(&ctx, bad, &unused);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << field;
    EXPECT_NE(st.error_message().find(field), std::string::npos) << st.error_message();
  }
}

}  // namespace
}  // namespace democap::e2e
