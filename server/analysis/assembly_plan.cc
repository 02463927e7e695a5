#include "server/analysis/assembly_plan.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <google/protobuf/util/json_util.h>

#include "server/analysis/arc_length.h"
#include "server/common/environment.h"
#include "server/common/proto_json.h"
#include "server/core/transforms.h"

namespace democap::analysis {
namespace {

namespace v1 = democap::v1;
using Eigen::Isometry3d;

Isometry3d PalmPose(const v1::Hand& h) {
  v1::Pose p;
  *p.mutable_position_m() = h.palm_position_m();
  *p.mutable_orientation() = h.palm_orientation();
  return core::ToEigen(p);
}

const v1::PartState* FindPart(const v1::Frame& f, const std::string& name) {
  for (const auto& p : f.parts()) {
    if (p.instance() == name) return &p;
  }
  return nullptr;
}

const v1::HandState* FindHand(const v1::Frame& f, v1::HandSide side) {
  for (const auto& h : f.hands()) {
    if (h.hand().side() == side) return &h;
  }
  return nullptr;
}

bool Holds(v1::GraspHolder g, v1::HandSide side) {
  if (g == v1::GRASP_HOLDER_BOTH) return true;
  return (g == v1::GRASP_HOLDER_LEFT && side == v1::HAND_SIDE_LEFT) ||
         (g == v1::GRASP_HOLDER_RIGHT && side == v1::HAND_SIDE_RIGHT);
}

v1::PlanStep ToPlanStep(Step s) {
  switch (s) {
    case Step::kApproachA:
      return v1::PLAN_STEP_APPROACH_A;
    case Step::kGraspA:
      return v1::PLAN_STEP_GRASP_A;
    case Step::kDepartA:
      return v1::PLAN_STEP_DEPART_A;
    case Step::kApproachAToB:
      return v1::PLAN_STEP_APPROACH_A_TO_B;
    case Step::kAssemble:
      return v1::PLAN_STEP_ASSEMBLE;
    case Step::kDepartAssembly:
      return v1::PLAN_STEP_DEPART_ASSEMBLY;
  }
  return v1::PLAN_STEP_UNSPECIFIED;
}

// Rotation vector of R (angle · axis), angle in [0, π].
Eigen::Vector3d Log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// The session's frames as indexed by tick, with the operating hand's palm.
class Session {
 public:
  explicit Session(const std::vector<v1::Frame>& frames) : frames_(frames) {
    for (size_t i = 0; i < frames.size(); ++i) index_[frames[i].tick()] = i;
  }
  const std::vector<v1::Frame>& frames() const { return frames_; }
  // Index of the frame at `tick`, or of the last one before it.
  size_t At(int64_t tick) const {
    auto it = index_.upper_bound(tick);
    if (it == index_.begin()) return 0;
    return std::prev(it)->second;
  }
  // Palm of `side` in frame i, interpolated between the nearest tracked frames.
  std::optional<Isometry3d> Palm(size_t i, v1::HandSide side) const {
    if (const auto* h = FindHand(frames_[i], side)) return PalmPose(h->hand());
    std::optional<size_t> lo, hi;
    for (size_t j = i; j-- > 0;) {
      if (FindHand(frames_[j], side)) {
        lo = j;
        break;
      }
    }
    for (size_t j = i + 1; j < frames_.size(); ++j) {
      if (FindHand(frames_[j], side)) {
        hi = j;
        break;
      }
    }
    if (!lo || !hi) return std::nullopt;
    const Isometry3d a = PalmPose(FindHand(frames_[*lo], side)->hand());
    const Isometry3d b = PalmPose(FindHand(frames_[*hi], side)->hand());
    const double u = static_cast<double>(i - *lo) / static_cast<double>(*hi - *lo);
    Isometry3d T = Isometry3d::Identity();
    T.translation() = (1 - u) * a.translation() + u * b.translation();
    T.linear() = Eigen::Quaterniond(a.rotation())
                     .slerp(u, Eigen::Quaterniond(b.rotation()))
                     .toRotationMatrix();
    return T;
  }
  Isometry3d PartPose(size_t i, const std::string& part) const {
    const auto* p = FindPart(frames_[i], part);
    return p ? core::ToEigen(p->pose()) : Isometry3d::Identity();
  }
  double TimeS(size_t i) const { return static_cast<double>(frames_[i].time_us()) * 1e-6; }

 private:
  const std::vector<v1::Frame>& frames_;
  std::map<int64_t, size_t> index_;
};

void AddSamples(const Trajectory& tr, google::protobuf::RepeatedPtrField<v1::PathSample>* out) {
  for (const auto& p : tr) {
    auto* ps = out->Add();
    ps->set_t_s(p.t_s);
    *ps->mutable_t_ref_palm() = ToTransform4x4(p.T);
  }
}

void FillKeys(const Trajectory& in_ref, const PlanOptions& o, v1::FineMotion* out) {
  auto filtered = LowPassTrajectory(in_ref, o.cutoff_hz);
  const Trajectory& path = filtered.ok() ? *filtered : in_ref;
  if (o.include_samples) {
    AddSamples(in_ref, out->mutable_raw());
    AddSamples(path, out->mutable_filtered());
  }
  if (in_ref.size() < 2) return;
  auto resampled = ResampleByArcLength(path, o.arc_length_intervals);
  if (!resampled.ok()) return;  // zero length: no fine motion to keep
  out->set_arc_length_m(resampled->back().s_m);
  auto keys = ExtractKeyLocations(*resampled, o.keys);
  if (!keys.ok()) return;
  for (const auto& k : *keys) {
    auto* kl = out->add_keys();
    *kl->mutable_t_ref_palm() = ToTransform4x4(k.T);
    kl->set_vx_m_s(k.velocity_m_s.x());
    kl->set_vy_m_s(k.velocity_m_s.y());
    kl->set_vz_m_s(k.velocity_m_s.z());
    kl->set_arc_length_fraction(k.s_fraction);
    kl->set_t_s(k.t_s);
    kl->set_curvature_1_m(k.curvature_1_m);
  }
}

// The finger's bones as the scene models them (HandCollisionGeometry,
// server/common/environment.h): capsules between the joints, radius
// max(4 mm, width / 2); the palm box (palm width × 24 mm × 90 mm) as 17
// segments along its length across its width, radius its half thickness
// (a rounded slab: within 0.3 mm of the box on its faces).
std::vector<Capsule> FingerCapsules(const v1::Hand& h, v1::Finger finger,
                                    const Isometry3d& T_part_world) {
  std::vector<Capsule> out;
  if (finger == v1::FINGER_PALM) {
    const Isometry3d T = T_part_world * PalmPose(h);
    const HandCollisionGeometry hand;
    const double half_w = hand.PalmWidth(h.palm_width_m()) / 2;
    const double half_l = hand.palm_length_m / 2;
    for (int k = 0; k < 17; ++k) {
      const double x = -half_w + 2 * half_w * k / 16.0;
      out.push_back({T * Eigen::Vector3d(x, 0, -half_l), T * Eigen::Vector3d(x, 0, half_l),
                     hand.palm_half_thickness_m});
    }
    return out;
  }
  const int d = static_cast<int>(finger);
  if (d >= h.digits_size()) return out;
  for (const auto& bone : h.digits(d).bones()) {
    out.push_back({T_part_world * core::ToEigen(bone.prev_joint_m()),
                   T_part_world * core::ToEigen(bone.next_joint_m()),
                   HandCollisionGeometry().BoneRadius(bone.width_m())});
  }
  return out;
}

// Screwing of a threaded mate: bolt (part_b) in the part_a frame.
void FillScrew(const Session& s, const std::string& part_a, const std::string& part_b, size_t from,
               size_t to, double advance_event_m, v1::ScrewOperation* out) {
  out->set_start_tick(s.frames()[from].tick());
  out->set_end_tick(s.frames()[to].tick());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> steps;
  Isometry3d prev = s.PartPose(from, part_a).inverse() * s.PartPose(from, part_b);
  const Isometry3d first = prev;
  for (size_t i = from + 1; i <= to; ++i) {
    const Isometry3d cur = s.PartPose(i, part_a).inverse() * s.PartPose(i, part_b);
    steps.push_back(Log(cur.rotation() * prev.rotation().transpose()));
    sum += steps.back();
    prev = cur;
  }
  if (sum.norm() < 1e-12) return;
  Eigen::Vector3d axis = sum.normalized();
  double angle = 0;
  for (const auto& w : steps) angle += w.dot(axis);
  const Eigen::Vector3d moved = prev.translation() - first.translation();
  if (moved.dot(axis) < 0) {
    axis = -axis;
    angle = -angle;
  }
  const double advance = advance_event_m > 0 ? advance_event_m : std::abs(moved.dot(axis));
  const double turns = angle / (2 * M_PI);
  out->set_axis_x(axis.x());
  out->set_axis_y(axis.y());
  out->set_axis_z(axis.z());
  out->set_turns(turns);
  out->set_advance_m(advance);
  if (std::abs(turns) > 1e-9) out->set_pitch_m(advance / std::abs(turns));
}

}  // namespace

v1::Transform4x4 ToTransform4x4(const Isometry3d& T) {
  v1::Transform4x4 m;
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m.add_m(M(r, c));
  }
  return m;
}

Isometry3d FromTransform4x4(const v1::Transform4x4& m) {
  Isometry3d T = Isometry3d::Identity();
  if (m.m_size() != 16) return T;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m.m(4 * r + c);
  }
  return T;
}

Result<v1::AssemblyPlan> BuildAssemblyPlan(const std::string& session_id,
                                           const std::string& assembly,
                                           const std::vector<v1::Frame>& frames,
                                           const std::vector<v1::Event>& events,
                                           const PlanOptions& o, const PlanModel& model) {
  const std::map<std::string, PartMesh>& part_meshes = model.part_meshes;
  if (frames.empty()) return InvalidArgument("plan: session " + session_id + " has no frames");
  for (size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].tick() <= frames[i - 1].tick()) {
      return InvalidArgument("plan: frame " + std::to_string(i) + " (tick " +
                             std::to_string(frames[i].tick()) + ") does not follow tick " +
                             std::to_string(frames[i - 1].tick()));
    }
  }
  if (!(o.cutoff_hz > 0) || o.arc_length_intervals < 10) {
    return InvalidArgument("plan: cut-off must be positive and arc_length_intervals at least 10");
  }
  // Checked here, not left to each fine motion, where a bad setting would
  // only leave the keys out.
  if (!(o.keys.min_spacing_fraction > 0 &&
        o.keys.min_spacing_fraction <= o.keys.max_spacing_fraction &&
        o.keys.max_spacing_fraction <= 1) ||
      !(o.keys.straight_turn_rad > 0)) {
    return InvalidArgument("plan: key spacing fractions must satisfy 0 < min (" +
                           std::to_string(o.keys.min_spacing_fraction) + ") <= max (" +
                           std::to_string(o.keys.max_spacing_fraction) +
                           ") <= 1 and the straight turn be positive");
  }
  std::vector<v1::Event> ev = events;
  if (ev.empty()) {
    for (const auto& f : frames) ev.insert(ev.end(), f.events().begin(), f.events().end());
  }
  std::stable_sort(ev.begin(), ev.end(),
                   [](const v1::Event& a, const v1::Event& b) { return a.tick() < b.tick(); });

  v1::AssemblyPlan plan;
  plan.set_session_id(session_id);
  plan.set_assembly(assembly);
  auto* st = plan.mutable_settings();
  st->set_cutoff_hz(o.cutoff_hz);
  st->set_max_key_spacing_fraction(o.keys.max_spacing_fraction);
  st->set_min_key_spacing_fraction(o.keys.min_spacing_fraction);
  st->set_straight_turn_deg(o.keys.straight_turn_rad * 180.0 / M_PI);
  st->set_grasp_radius_m(o.segmentation.grasp_radius_m);
  st->set_mate_radius_m(o.segmentation.mate_radius_m);
  st->set_arc_length_intervals(o.arc_length_intervals);

  const Session s(frames);
  int64_t window_start_tick = frames.front().tick();
  int64_t prev_assembled_tick = frames.front().tick() - 1;
  int index = 0;
  for (size_t ei = 0; ei < ev.size(); ++ei) {
    const v1::Event& e = ev[ei];
    if (e.kind() != v1::EVENT_KIND_ASSEMBLED) continue;
    const std::string where = "plan: step " + std::to_string(index) + " (mate " + e.mate() + ")";
    auto* step = plan.add_steps();
    step->set_index(index++);
    step->set_assembled_tick(e.tick());
    step->set_mate(e.mate());
    step->set_part_a(e.other_part());
    step->set_part_b(e.part());

    const size_t as = s.At(e.tick());
    const size_t pre = as > 0 && frames[as].tick() == e.tick() ? as - 1 : as;
    const v1::PartState* pa = FindPart(frames[pre], e.other_part());
    const v1::PartState* pb = FindPart(frames[pre], e.part());
    if (!pa || !pb) return FailedPrecondition(where + ": its parts are not in the frame before it");
    const bool a_held = pa->grasped_by() != v1::GRASP_HOLDER_NONE;
    const bool b_held = pb->grasped_by() != v1::GRASP_HOLDER_NONE;
    const v1::PartState* moving = (a_held && !b_held) ? pa : pb;
    const v1::PartState* mating = moving == pa ? pb : pa;
    step->set_moving_part(moving->instance());
    step->set_mating_part(mating->instance());
    std::set<std::string> moving_set, fixed_set;
    for (const auto& p : frames[pre].parts()) {
      if (p.body() == moving->body()) {
        step->add_moving_parts(p.instance());
        moving_set.insert(p.instance());
      } else if (p.body() == mating->body()) {
        step->add_fixed_parts(p.instance());
        fixed_set.insert(p.instance());
      }
    }
    if (model.graph) {
      std::set<std::string> made = moving_set;
      made.insert(fixed_set.begin(), fixed_set.end());
      if (const int n = model.graph->FindNode(made); n >= 0) step->set_and_or_node(n);
      if (const int k = model.graph->FindStep(moving_set, fixed_set); k >= 0)
        step->set_and_or_step(k);
    }

    // The grasp: the latest GRASP of the moving sub-assembly by a hand that holds it.
    const v1::Event* grasp = nullptr;
    for (size_t j = ei; j-- > 0;) {
      if (ev[j].kind() == v1::EVENT_KIND_GRASP && moving_set.count(ev[j].part()) &&
          (moving->grasped_by() == v1::GRASP_HOLDER_NONE ||
           Holds(moving->grasped_by(), ev[j].hand()))) {
        grasp = &ev[j];
        break;
      }
    }
    if (!grasp)
      return FailedPrecondition(where + ": no GRASP of " + moving->instance() + " before it");
    const v1::HandSide hand = grasp->hand();
    step->set_hand(hand);
    const v1::Event* release = nullptr;
    for (size_t j = ei + 1; j < ev.size() && !release; ++j) {
      if (ev[j].kind() == v1::EVENT_KIND_RELEASE && ev[j].hand() == hand) release = &ev[j];
    }
    const v1::Event* next_grasp = nullptr;
    const int64_t release_tick = release ? release->tick() : frames.back().tick();
    for (size_t j = ei + 1; j < ev.size() && !next_grasp; ++j) {
      if (ev[j].kind() == v1::EVENT_KIND_GRASP && ev[j].hand() == hand &&
          ev[j].tick() > release_tick) {
        next_grasp = &ev[j];
      }
    }
    step->set_release_tick(release_tick);

    // The operation's window: from the previous release to the next grasp by this hand.
    size_t w0 = s.At(std::min(window_start_tick, grasp->tick()));
    size_t w1 = s.At(next_grasp ? next_grasp->tick() : frames.back().tick());
    while (w0 < w1 && !s.Palm(w0, hand)) ++w0;
    while (w1 > w0 && !s.Palm(w1, hand)) --w1;
    const size_t g = s.At(grasp->tick());
    if (!s.Palm(g, hand)) return FailedPrecondition(where + ": the grasping hand is never tracked");
    const std::string& mv = moving->instance();
    const std::string& mt = mating->instance();
    const Isometry3d T_world_moving_at_grasp = s.PartPose(g, mv);

    SegmentationInput in;
    std::vector<Isometry3d> world_palm;
    for (size_t i = w0; i <= w1; ++i) {
      const Isometry3d palm = *s.Palm(i, hand);
      world_palm.push_back(palm);
      in.gripper.push_back({s.TimeS(i), palm});
      in.gripper_in_mate.push_back({s.TimeS(i), s.PartPose(i, mt).inverse() * palm});
    }
    in.grasp_t_s = s.TimeS(g);
    in.assembled_t_s = std::max(in.grasp_t_s, s.TimeS(as));
    in.release_t_s = std::max(in.assembled_t_s, s.TimeS(s.At(release_tick)));
    in.grasp_t_s = std::max(in.grasp_t_s, in.gripper.front().t_s);
    in.release_t_s = std::min(in.release_t_s, in.gripper.back().t_s);
    in.assembled_t_s = std::clamp(in.assembled_t_s, in.grasp_t_s, in.release_t_s);
    auto segs = SegmentOperation(in, o.segmentation);
    if (!segs.ok()) return FailedPrecondition(where + ": " + segs.status().message());
    auto tick_of = [&](size_t k) { return frames[w0 + k].tick(); };
    for (const auto& sg : *segs) {
      auto* out = step->add_segments();
      out->set_step(ToPlanStep(sg.step));
      out->set_fine(IsFine(sg.step));
      out->set_start_tick(tick_of(sg.begin));
      out->set_end_tick(tick_of(sg.end));
    }

    // Grasp: palm and contacts in the moving part's frame.
    auto* gr = step->mutable_grasp();
    gr->set_part(mv);
    gr->set_tick(grasp->tick());
    *gr->mutable_t_part_palm() =
        ToTransform4x4(T_world_moving_at_grasp.inverse() * *s.Palm(g, hand));
    for (size_t back = 0; back <= 5 && back <= g && gr->contacts().empty(); ++back) {
      const size_t i = g - back;
      const v1::HandState* hs = FindHand(frames[i], hand);
      if (!hs) continue;
      const Isometry3d T_part_world = s.PartPose(i, mv).inverse();
      for (const auto& c : hs->contacts()) {
        bool touches = false;
        for (const auto& p : c.parts()) touches = touches || p == mv;
        if (!touches) continue;
        Eigen::Vector3d w = core::ToEigen(hs->hand().palm_position_m());
        const int d = static_cast<int>(c.finger());
        if (c.finger() != v1::FINGER_PALM && d < hs->hand().digits_size() &&
            hs->hand().digits(d).bones_size() == 4) {
          w = core::ToEigen(hs->hand().digits(d).bones(v1::BONE_DISTAL).next_joint_m());
        }
        Eigen::Vector3d p = T_part_world * w;
        auto* cp = gr->add_contacts();
        if (auto mesh = part_meshes.find(mv); mesh != part_meshes.end()) {
          auto on = NearestMeshContact(mesh->second,
                                       FingerCapsules(hs->hand(), c.finger(), T_part_world));
          if (on.ok()) {
            p = on->point_m;
            cp->set_on_mesh(true);
            cp->set_gap_m(on->gap_m);
          }
        }
        cp->set_finger(c.finger());
        cp->set_point_x_m(p.x());
        cp->set_point_y_m(p.y());
        cp->set_point_z_m(p.z());
        gr->set_contacts_tick(frames[i].tick());
      }
    }

    // Approach and departure points in the local part frames (recorded poses).
    auto via = [&](size_t k, const std::string& ref, size_t ref_index, v1::ViaPoint* out) {
      out->set_tick(tick_of(k));
      out->set_reference_part(ref);
      out->set_reference_tick(frames[ref_index].tick());
      *out->mutable_t_part_palm() =
          ToTransform4x4(s.PartPose(ref_index, ref).inverse() * world_palm[k]);
    };
    const auto& sv = *segs;
    via(sv[1].begin, mv, w0 + sv[1].begin, step->mutable_approach_a());
    via(sv[2].end, mv, g, step->mutable_depart_a());
    via(sv[4].begin, mt, w0 + sv[4].begin, step->mutable_approach_b());
    via(sv[5].end, mt, w0 + sv[5].end, step->mutable_depart_assembly());

    auto gross = [&](const Segment& sg, v1::GrossMotion* out) {
      out->set_start_tick(tick_of(sg.begin));
      out->set_goal_tick(tick_of(sg.end));
      *out->mutable_t_world_start() = ToTransform4x4(world_palm[sg.begin]);
      *out->mutable_t_world_goal() = ToTransform4x4(world_palm[sg.end]);
    };
    gross(sv[0], step->mutable_gross_approach_a());
    gross(sv[3], step->mutable_gross_approach_a_to_b());

    for (const Segment& sg : sv) {
      if (!IsFine(sg.step)) continue;
      auto* fm = step->add_fine();
      fm->set_step(ToPlanStep(sg.step));
      fm->set_start_tick(tick_of(sg.begin));
      fm->set_end_tick(tick_of(sg.end));
      const bool at_pick = sg.step == Step::kGraspA || sg.step == Step::kDepartA;
      fm->set_reference_part(at_pick ? mv : mt);
      fm->set_reference_fixed(at_pick);
      if (at_pick) fm->set_reference_tick(grasp->tick());
      Trajectory rel;
      for (size_t k = sg.begin; k <= sg.end; ++k) {
        const Isometry3d ref = at_pick ? T_world_moving_at_grasp : s.PartPose(w0 + k, mt);
        rel.push_back({s.TimeS(w0 + k), ref.inverse() * world_palm[k]});
      }
      FillKeys(rel, o, fm);
    }

    // Screwing of a threaded mate (part_b is the bolt).
    const v1::Event* first_progress = nullptr;
    const v1::Event* done = nullptr;
    for (size_t j = 0; j <= ei; ++j) {
      if (ev[j].tick() <= prev_assembled_tick || ev[j].mate() != e.mate()) continue;
      if (ev[j].kind() == v1::EVENT_KIND_SCREW_PROGRESS && !first_progress) first_progress = &ev[j];
      if (ev[j].kind() == v1::EVENT_KIND_SCREW_DONE) done = &ev[j];
    }
    if (first_progress) {
      FillScrew(s, e.other_part(), e.part(), s.At(first_progress->tick()),
                s.At(done ? done->tick() : e.tick()), done ? done->value() : 0.0,
                step->add_screws());
    }

    window_start_tick = release_tick;
    prev_assembled_tick = e.tick();
  }
  return plan;
}

Result<std::string> PlanToJson(const v1::AssemblyPlan& plan) {
  return MessageToJson(plan, {.multiline = true});
}

Result<v1::AssemblyPlan> PlanFromJson(const std::string& json) {
  v1::AssemblyPlan plan;
  const auto st = google::protobuf::util::JsonStringToMessage(json, &plan);
  if (!st.ok()) return InvalidArgument("plan JSON: " + std::string(st.message()));
  return plan;
}

}  // namespace democap::analysis
