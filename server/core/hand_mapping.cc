#include "server/core/hand_mapping.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "server/common/clock.h"
#include "server/core/transforms.h"

namespace democap::core {
namespace {

using democap::v1::HandControlMode;
using democap::v1::HandMapping;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// A zero field takes its default; anything else must be finite and positive.
Status Fill(double* v, double def, const std::string& field) {
  if (std::isnan(*v)) return InvalidArgument(field + ": NaN");
  if (!std::isfinite(*v)) return InvalidArgument(field + ": " + Num(*v) + " is not finite");
  if (*v < 0) return InvalidArgument(field + ": " + Num(*v) + " is negative");
  if (*v == 0) *v = def;
  return Status::Ok();
}

Status CheckMode(HandControlMode mode, const std::string& field) {
  if (democap::v1::HandControlMode_IsValid(mode)) return Status::Ok();
  return InvalidArgument(field + ": unknown mode " + std::to_string(static_cast<int>(mode)));
}

void Translate(const Eigen::Vector3d& by, democap::v1::Vec3* v) {
  ToProto(Eigen::Vector3d(ToEigen(*v) + by), v);
}

// The tracked hand moved rigidly by `by`: orientation and shape unchanged.
void TranslateHand(const Eigen::Vector3d& by, democap::v1::Hand* hand) {
  Translate(by, hand->mutable_palm_position_m());
  for (auto& digit : *hand->mutable_digits())
    for (auto& bone : *digit.mutable_bones()) {
      Translate(by, bone.mutable_prev_joint_m());
      Translate(by, bone.mutable_next_joint_m());
    }
}

HandControlMode Override(const HandMapping& m, int side) {
  return side == 0 ? m.left_mode() : m.right_mode();
}

// The mode of this tick: the override, else the rule with hysteresis
// (position → velocity beyond gross_distance_m, velocity → position within
// fine_distance_m; in between a hand keeps its mode).
HandControlMode Decide(const HandMapping& m, int side, HandControlMode now,
                       std::optional<double> distance_m) {
  if (HandControlMode o = Override(m, side); o != democap::v1::HAND_CONTROL_MODE_UNSPECIFIED)
    return o;
  if (!distance_m) return now;
  if (now == democap::v1::HAND_CONTROL_MODE_POSITION && *distance_m > m.gross_distance_m())
    return democap::v1::HAND_CONTROL_MODE_VELOCITY;
  if (now == democap::v1::HAND_CONTROL_MODE_VELOCITY && *distance_m < m.fine_distance_m())
    return democap::v1::HAND_CONTROL_MODE_POSITION;
  return now;
}

}  // namespace

Result<HandMapping> ResolveHandMapping(const HandMapping& in, const std::string& prefix) {
  HandMapping m = in;
  double v;
  for (auto [get, set, def, name] : {
           std::tuple{&HandMapping::position_scale, &HandMapping::set_position_scale,
                      kDefaultPositionScale, "position_scale"},
           std::tuple{&HandMapping::velocity_gain_per_s, &HandMapping::set_velocity_gain_per_s,
                      kDefaultVelocityGainPerS, "velocity_gain_per_s"},
           std::tuple{&HandMapping::dead_zone_m, &HandMapping::set_dead_zone_m, kDefaultDeadZoneM,
                      "dead_zone_m"},
           std::tuple{&HandMapping::cap_m, &HandMapping::set_cap_m, kDefaultCapM, "cap_m"},
           std::tuple{&HandMapping::fine_distance_m, &HandMapping::set_fine_distance_m,
                      kDefaultFineDistanceM, "fine_distance_m"},
           std::tuple{&HandMapping::gross_distance_m, &HandMapping::set_gross_distance_m,
                      kDefaultGrossDistanceM, "gross_distance_m"},
       }) {
    v = (m.*get)();
    DEMOCAP_RETURN_IF_ERROR(Fill(&v, def, prefix + name));
    (m.*set)(v);
  }
  if (m.position_scale() > 10)
    return InvalidArgument(prefix + "position_scale: " + Num(m.position_scale()) +
                           " is above 10 (resolution lost beyond use)");
  if (m.dead_zone_m() >= m.cap_m())
    return InvalidArgument(prefix + "dead_zone_m: " + Num(m.dead_zone_m()) +
                           " m is not below cap_m " + Num(m.cap_m()) +
                           " m (no displacement would move the hand)");
  if (m.fine_distance_m() >= m.gross_distance_m())
    return InvalidArgument(prefix + "fine_distance_m: " + Num(m.fine_distance_m()) +
                           " m is not below gross_distance_m " + Num(m.gross_distance_m()) +
                           " m (the hysteresis band would be empty)");
  DEMOCAP_RETURN_IF_ERROR(CheckMode(m.left_mode(), prefix + "left_mode"));
  DEMOCAP_RETURN_IF_ERROR(CheckMode(m.right_mode(), prefix + "right_mode"));
  return m;
}

Eigen::Vector3d VelocityCommand(const HandMapping& m, const Eigen::Vector3d& d_m) {
  const double d = d_m.norm();
  if (d <= m.dead_zone_m()) return Eigen::Vector3d::Zero();
  const double speed = m.velocity_gain_per_s() * (std::min(d, m.cap_m()) - m.dead_zone_m());
  return d_m * (speed / d);
}

void SetOptions(const HandMapping& resolved, HandMappingState* state) {
  state->options = resolved;
  for (HandMappingSide& s : state->sides) s.reanchor = true;
}

void MapHands(const TargetDistance& target, HandMappingState* state, TickHands* hands,
              democap::v1::Frame* frame) {
  const HandMapping& m = state->options;
  *frame->mutable_hand_mapping() = m;
  for (int side = 0; side < 2; ++side) {
    auto& hand = side == 0 ? hands->left : hands->right;
    HandMappingSide& s = state->sides[side];
    if (!hand) {
      s.tracked = false;
      continue;
    }
    const Eigen::Vector3d p = ToEigen(hand->palm_position_m());
    if (!s.seen) s.virtual_m = p;  // a new hand starts where it is tracked
    const std::optional<double> distance = target(side);
    const HandControlMode mode = Decide(m, side, s.mode, distance);
    // Re-anchor at a switch, on reappearing and after new options, so that
    // the virtual palm continues from where it was.
    const bool reanchor = !s.seen || !s.tracked || s.reanchor || mode != s.mode;
    if (reanchor) {
      s.anchor_tracked_m = p;
      s.anchor_virtual_m = s.virtual_m;
      s.neutral_m = p;
    }
    s.mode = mode;
    s.seen = s.tracked = true;
    s.reanchor = false;
    Eigen::Vector3d v_m_s;
    if (mode == democap::v1::HAND_CONTROL_MODE_VELOCITY) {
      v_m_s = VelocityCommand(m, p - s.neutral_m);
      s.virtual_m += v_m_s * kTickS;
    } else {
      s.virtual_m = s.anchor_virtual_m + m.position_scale() * (p - s.anchor_tracked_m);
      v_m_s = m.position_scale() * ToEigen(hand->palm_velocity_m_s());
    }
    for (auto& hs : *frame->mutable_hands()) {
      if ((hs.hand().side() == democap::v1::HAND_SIDE_LEFT) != (side == 0)) continue;
      *hs.mutable_tracked() = *hand;
      hs.set_mode(mode);
      if (mode == democap::v1::HAND_CONTROL_MODE_VELOCITY)
        ToProto(s.neutral_m, hs.mutable_neutral_m());
      hs.set_target_distance_m(distance && std::isfinite(*distance) ? *distance : -1);
    }
    TranslateHand(s.virtual_m - p, &*hand);
    ToProto(s.virtual_m, hand->mutable_palm_position_m());  // exactly, not p + (v − p)
    ToProto(v_m_s, hand->mutable_palm_velocity_m_s());
    for (auto& hs : *frame->mutable_hands())
      if ((hs.hand().side() == democap::v1::HAND_SIDE_LEFT) == (side == 0))
        *hs.mutable_hand() = *hand;
  }
}

void EncodeHandMapping(const HandMappingState& state, std::string* out) {
  const auto Int = [&](int64_t v) {
    const auto u = static_cast<uint64_t>(v);
    for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((u >> (8 * i)) & 0xff));
  };
  const auto Double = [&](double d) {
    uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    Int(static_cast<int64_t>(bits));
  };
  const auto Vec = [&](const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Double(v[i]);
  };
  const HandMapping& m = state.options;
  for (double d : {m.position_scale(), m.velocity_gain_per_s(), m.dead_zone_m(), m.cap_m(),
                   m.fine_distance_m(), m.gross_distance_m()})
    Double(d);
  Int(m.left_mode());
  Int(m.right_mode());
  for (const HandMappingSide& s : state.sides) {
    Int(s.mode);
    out->push_back(s.seen ? 1 : 0);
    out->push_back(s.tracked ? 1 : 0);
    out->push_back(s.reanchor ? 1 : 0);
    Vec(s.anchor_tracked_m);
    Vec(s.anchor_virtual_m);
    Vec(s.neutral_m);
    Vec(s.virtual_m);
  }
}

}  // namespace democap::core
