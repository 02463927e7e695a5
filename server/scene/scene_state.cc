#include "server/scene/scene_state.h"

#include <cstring>

namespace democap::scene {
namespace {

class Encoder {
 public:
  void Int(int64_t v) {
    const auto u = static_cast<uint64_t>(v);
    for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
  }
  void Bool(bool b) { out_.push_back(b ? 1 : 0); }
  void Double(double d) {
    uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    Int(static_cast<int64_t>(bits));
  }
  void Float(float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    Int(bits);
  }
  void String(const std::string& s) {
    Int(static_cast<int64_t>(s.size()));
    out_ += s;
  }
  void Vec(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Double(v[i]);
  }
  void Quat(const Eigen::Quaterniond& q) {
    for (int i = 0; i < 4; ++i) Double(q.coeffs()[i]);
  }
  void Iso(const Eigen::Isometry3d& t) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) Double(t.matrix()(r, c));
  }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

}  // namespace

std::string SceneState::Encode() const {
  Encoder e;
  e.Int(static_cast<int64_t>(parts.size()));
  for (const PartState& p : parts) {
    e.Int(p.body);
    e.Iso(p.T_body_part);
  }
  e.Int(static_cast<int64_t>(bodies.size()));
  for (const BodyState& b : bodies) {
    e.Int(static_cast<int64_t>(b.parts.size()));
    for (int p : b.parts) e.Int(p);
    for (float f : b.engine_pose) e.Float(f);
    e.Iso(b.T_world_body);
    e.Vec(b.v_m_s);
    e.Vec(b.w_rad_s);
    e.Int(b.activation);
    e.Float(b.deactivation_time_s);
    e.Double(b.mass_kg);
    e.Vec(b.inertia_kg_m2);
    for (const GraspHysteresis& g : b.grasp) {
      e.Bool(g.grasped());
      e.Int(g.run());
    }
    e.Int(b.driver);
    e.Iso(b.T_palm_body);
    e.Iso(b.target_prev);
    e.Iso(b.target);
    e.Bool(b.fixed);
    e.Bool(b.constrained);
    e.String(b.last_guidance);
  }
  for (const auto& h : hands) {
    e.Bool(h.has_value());
    if (!h) continue;
    for (int i = 0; i < kBonesPerHand; ++i) {
      e.Bool(h->present[i]);
      e.Double(h->radius_m[i]);
      e.Vec(h->prev_m[i]);
      e.Vec(h->next_m[i]);
    }
    e.Iso(h->T_world_palm);
    e.Vec(h->palm_half_m);
  }
  e.Bool(order.has_value());
  if (order) {
    e.Int(static_cast<int64_t>(order->sub_assemblies().size()));
    for (const auto& sub : order->sub_assemblies()) {
      e.Int(static_cast<int64_t>(sub.size()));
      for (const auto& part : sub) e.String(part);
    }
    e.Int(static_cast<int64_t>(order->mates_done().size()));
    for (const auto& mate : order->mates_done()) e.String(mate);
  }
  e.Int(static_cast<int64_t>(mate_was_satisfied.size()));
  for (bool b : mate_was_satisfied) e.Bool(b);
  e.Int(static_cast<int64_t>(screws.size()));
  for (const ScrewState& s : screws) {
    e.Int(s.mate);
    // ScrewJoint's net rotation, through its public view: turns() is
    // θ/360, advance_m() the clamped advance.
    e.Double(s.joint.pitch_m());
    e.Double(s.joint.thread_length_m());
    e.Double(s.joint.turns());
    e.Double(s.joint.advance_m());
    e.Double(s.reported_deg);
    e.Bool(s.driver_prev.has_value());
    if (s.driver_prev) e.Quat(*s.driver_prev);
    e.Bool(s.join_refused);
  }
  e.String(last_tutorial);
  if (!robots.empty()) {
    e.Int(static_cast<int64_t>(robots.size()));
    for (const RobotState& r : robots) {
      e.Int(r.side);
      e.Int(r.sample);
      e.Int(r.next_instruction);
      e.Int(static_cast<int64_t>(r.q.size()));
      for (double q : r.q) e.Double(q);
      e.Double(r.commanded_width_m);
      for (double p : r.pad_m) e.Double(p);
      e.Double(r.pad_target_m);
      e.Bool(r.waiting);
      e.Int(r.settle_ticks);
      e.Double(r.spindle_deg);
      e.Double(r.spindle_left_deg);
      e.Bool(r.holds_inserted);
    }
  }
  std::string out = e.Take();
  if (hand_mapping) core::EncodeHandMapping(*hand_mapping, &out);
  return out;
}

uint64_t SceneState::Hash() const {
  uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64-bit offset basis
  for (char c : Encode()) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;  // FNV prime
  }
  return h;
}

bool SceneState::operator==(const SceneState& other) const { return Encode() == other.Encode(); }

democap::v1::GraspHolder Holder(const SceneState& s, int part) {
  const BodyState& b = s.bodies[s.parts[part].body];
  const bool l = b.grasp[0].grasped(), r = b.grasp[1].grasped();
  return l && r ? democap::v1::GRASP_HOLDER_BOTH
         : l    ? democap::v1::GRASP_HOLDER_LEFT
         : r    ? democap::v1::GRASP_HOLDER_RIGHT
                : democap::v1::GRASP_HOLDER_NONE;
}

}  // namespace democap::scene
