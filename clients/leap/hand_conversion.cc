// ConvertHand (leap_json.h): one Leap hand and its five fingers into the
// democap hand model (docs/leap.md: the palm basis, the metacarpal
// reconstruction, the bone bases).
#include "clients/leap/leap_json.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "clients/leap/json_fields.h"

namespace democap::leap {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using internal::FieldPath;
using internal::GetBool;
using internal::GetFraction;
using internal::GetInt;
using internal::GetNumber;
using internal::GetOptionalVec3;
using internal::GetString;
using internal::GetUnitVec3;
using internal::GetVec3;
using internal::Index;
using internal::Num;
using nlohmann::json;

constexpr double kMmPerM = 1000.0;
constexpr int kFingers = 5;
constexpr const char* kFingerNames[kFingers] = {"thumb", "index", "middle", "ring", "pinky"};

// Base of the metacarpal (Leap's carpPosition) of the index..pinky fingers in
// the palm frame, in palm widths from the palm position: along the palm
// direction, toward the back of the hand (-palmNormal), toward the pinky.
// Mean of four hands from real Leap service frames that have carpPosition
// (two left, two right, two service versions; each within ±0.01 of the mean):
// Leap's skeleton places them on a fixed, size-scaled template. docs/leap.md.
struct CarpalOffset {
  double forward, back, ulnar;
};
constexpr CarpalOffset kCarpalOffsets[kFingers] = {
    {0.0, 0.0, 0.0},  // thumb: zero-length metacarpal at mcpPosition, as in Leap's model
    {-0.518, 0.155, -0.138}, {-0.482, 0.166, -0.007},
    {-0.468, 0.142, 0.124},  {-0.497, 0.058, 0.252},
};
// palmWidth / |mcp(index) - mcp(pinky)| in the same four frames: 1.414, 1.403,
// 1.407, 1.420.
constexpr double kPalmWidthPerKnuckleSpan = 1.411;

// Bone y (FillDigit): "closest to the back of the hand" for bones more than
// 30° off the palm normal whose dorsal side agrees with it to 30°; the dorsal
// side for bones within 15° of the normal or 60° off it; linear in between.
constexpr double kNearNormalSine = 0.2588;  // sin 15°
constexpr double kOffNormalSine = 0.5;      // sin 30°
constexpr double kDisagree = 0.5;           // cos 60°
constexpr double kAgree = 0.8660;           // cos 30°

// Below this (mm) a bone has no direction of its own.
constexpr double kMinBoneLengthMm = 1e-6;

void SetVec3(const Vector3d& v, democap::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

// Millimetres (or mm/s) to metres (m/s). A division, so that 1 m is exactly
// the JSON's 1000 mm.
void SetMm(const Vector3d& mm, democap::v1::Vec3* out) {
  out->set_x(mm.x() / kMmPerM);
  out->set_y(mm.y() / kMmPerM);
  out->set_z(mm.z() / kMmPerM);
}

// The rotation whose columns are the orthonormal, right-handed basis x, y, z.
void SetRotation(const Vector3d& x, const Vector3d& y, const Vector3d& z, democap::v1::Quat* out) {
  Matrix3d m;
  m.col(0) = x;
  m.col(1) = y;
  m.col(2) = z;
  Quaterniond q(m);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;  // one of ±q, for stable output
  out->set_w(q.w());
  out->set_x(q.x());
  out->set_y(q.y());
  out->set_z(q.z());
}

// 0 at or below lo, 1 at or above hi, linear between.
double Ramp(double v, double lo, double hi) { return std::clamp((v - lo) / (hi - lo), 0.0, 1.0); }

// `y` carried from the bone axis `from` to `to` by the smallest rotation
// between them (parallel transport), made exactly perpendicular to `to`.
Vector3d Transport(const Vector3d& y, const Vector3d& from, const Vector3d& to) {
  const Vector3d moved = Quaterniond::FromTwoVectors(from, to) * y;
  return (moved - moved.dot(to) * to).normalized();
}

struct PalmFrame {
  Vector3d x, y, z;  // proto's palm basis: y = -normal, z = -direction, x = y × z
  Vector3d ulnar;    // unit toward the pinky: x for a right hand, -x for a left one
};

struct FingerInput {
  Vector3d mcp, pip, dip, tip;
  std::optional<Vector3d> carp;  // metacarpal base, when the JSON has it
  double width_mm = 0;
  bool extended = false;
};

Result<FingerInput> ReadFinger(const json& p, std::string_view path) {
  FingerInput f;
  LEAP_ASSIGN_OR_RETURN(f.mcp, GetVec3(p, path, "mcpPosition"));
  LEAP_ASSIGN_OR_RETURN(f.pip, GetVec3(p, path, "pipPosition"));
  LEAP_ASSIGN_OR_RETURN(f.dip, GetVec3(p, path, "dipPosition"));
  // btipPosition is the distal bone's end; tipPosition may be a little beyond it.
  std::optional<Vector3d> btip;
  LEAP_ASSIGN_OR_RETURN(btip, GetOptionalVec3(p, path, "btipPosition"));
  if (btip) {
    f.tip = *btip;
  } else {
    LEAP_ASSIGN_OR_RETURN(f.tip, GetVec3(p, path, "tipPosition"));
  }
  LEAP_ASSIGN_OR_RETURN(f.carp, GetOptionalVec3(p, path, "carpPosition"));
  LEAP_ASSIGN_OR_RETURN(f.width_mm, GetNumber(p, path, "width"));
  if (f.width_mm <= 0) {
    return InvalidArgument(FieldPath(path, "width") + ": " + Num(f.width_mm) + " is not positive");
  }
  LEAP_ASSIGN_OR_RETURN(f.extended, GetBool(p, path, "extended"));
  return f;
}

// Fills digit's 4 bones from the joints carp, mcp, pip, dip, tip (mm).
void FillDigit(const std::array<Vector3d, 5>& joints, const FingerInput& f, const PalmFrame& palm,
               democap::v1::Digit* digit) {
  // Bone axes (prev → next); a zero-length bone (the thumb's metacarpal) takes
  // the next bone's axis, failing that the previous one's, failing that the palm's.
  std::array<std::optional<Vector3d>, 4> own;
  for (size_t k = 0; k < 4; ++k) {
    const Vector3d v = joints[k + 1] - joints[k];
    if (v.norm() > kMinBoneLengthMm) own[k] = v.normalized();
  }
  std::array<Vector3d, 4> z;  // bone z = -axis
  for (size_t k = 0; k < 4; ++k) {
    std::optional<Vector3d> axis = own[k];
    for (size_t j = k + 1; !axis && j < 4; ++j) axis = own[j];
    for (size_t j = k; !axis && j > 0; --j) axis = own[j - 1];
    z[k] = axis ? Vector3d(-*axis) : palm.z;
  }
  // y: the unit vector perpendicular to the bone closest to the back of the
  // hand, on the finger's dorsal side. No rule of the bone's direction alone
  // can be continuous (the closest to the back is undefined along the palm
  // normal and flips sign across it, which curled fingers cross), so each bone
  // also gets its parent's y carried along the joint's bend (parallel
  // transport from the palm's y): the sign comes from it, and it takes over
  // where the two disagree or the bone nears the normal. docs/leap.md.
  std::array<Vector3d, 4> y;
  for (size_t k = 0; k < 4; ++k) {
    const Vector3d dorsal =
        k == 0 ? Transport(palm.y, palm.z, z[0]) : Transport(y[k - 1], z[k - 1], z[k]);
    const Vector3d p = palm.y - palm.y.dot(z[k]) * z[k];
    const double sine = p.norm();  // of the angle between the bone and the palm normal
    Vector3d closest = sine > 0 ? Vector3d(p / sine) : dorsal;
    double agree = closest.dot(dorsal);
    if (agree < 0) {
      closest = -closest;
      agree = -agree;
    }
    const double t = Ramp(sine, kNearNormalSine, kOffNormalSine) * Ramp(agree, kDisagree, kAgree);
    const Vector3d blend = t * closest + (1 - t) * dorsal;
    y[k] = (blend - blend.dot(z[k]) * z[k]).normalized();
  }

  for (size_t k = 0; k < 4; ++k) {
    democap::v1::Bone* bone = digit->add_bones();
    SetMm(joints[k], bone->mutable_prev_joint_m());
    SetMm(joints[k + 1], bone->mutable_next_joint_m());
    bone->set_width_m(f.width_mm / kMmPerM);
    SetRotation(y[k].cross(z[k]), y[k], z[k], bone->mutable_rotation());
  }
  digit->set_extended(f.extended);
}

}  // namespace

Result<democap::v1::Hand> ConvertHand(const json& hand, const std::vector<PointableRef>& pointables,
                                      std::string_view frame_path, size_t hand_index) {
  const std::string hp = Index(FieldPath(frame_path, "hands"), hand_index);
  if (!hand.is_object()) {
    return InvalidArgument(hp + ": expected an object, got " + hand.type_name());
  }
  democap::v1::Hand out;
  int64_t id;
  LEAP_ASSIGN_OR_RETURN(id, GetInt(hand, hp, "id"));
  std::string type;
  LEAP_ASSIGN_OR_RETURN(type, GetString(hand, hp, "type"));
  democap::v1::HandSide side;
  if (type == "left") {
    side = democap::v1::HAND_SIDE_LEFT;
  } else if (type == "right") {
    side = democap::v1::HAND_SIDE_RIGHT;
  } else {
    return InvalidArgument(FieldPath(hp, "type") + ": \"" + type +
                           "\" is neither \"left\" nor \"right\"");
  }
  Vector3d position, normal, direction, velocity;
  LEAP_ASSIGN_OR_RETURN(position, GetVec3(hand, hp, "palmPosition"));
  LEAP_ASSIGN_OR_RETURN(normal, GetUnitVec3(hand, hp, "palmNormal"));
  LEAP_ASSIGN_OR_RETURN(direction, GetUnitVec3(hand, hp, "direction"));
  LEAP_ASSIGN_OR_RETURN(velocity, GetVec3(hand, hp, "palmVelocity"));
  double grab, pinch, confidence, time_visible;
  LEAP_ASSIGN_OR_RETURN(grab, GetFraction(hand, hp, "grabStrength"));
  LEAP_ASSIGN_OR_RETURN(pinch, GetFraction(hand, hp, "pinchStrength"));
  LEAP_ASSIGN_OR_RETURN(confidence, GetFraction(hand, hp, "confidence"));
  LEAP_ASSIGN_OR_RETURN(time_visible, GetNumber(hand, hp, "timeVisible"));
  if (time_visible < 0) {
    return InvalidArgument(FieldPath(hp, "timeVisible") + ": " + Num(time_visible) +
                           " is negative");
  }
  std::optional<double> palm_width;
  if (hand.contains("palmWidth")) {
    LEAP_ASSIGN_OR_RETURN(palm_width, GetNumber(hand, hp, "palmWidth"));
    if (*palm_width <= 0) {
      return InvalidArgument(FieldPath(hp, "palmWidth") + ": " + Num(*palm_width) +
                             " is not positive");
    }
  }

  // Palm basis. direction and palmNormal are perpendicular only to the 6
  // printed digits: keep the normal, make the direction perpendicular to it.
  PalmFrame palm;
  palm.y = -normal;
  const Vector3d z_raw = -direction - (-direction).dot(palm.y) * palm.y;
  if (z_raw.norm() < 0.1) {
    return InvalidArgument(FieldPath(hp, "direction") + ": (nearly) parallel to palmNormal");
  }
  palm.z = z_raw.normalized();
  palm.x = palm.y.cross(palm.z);
  palm.ulnar = side == democap::v1::HAND_SIDE_RIGHT ? palm.x : Vector3d(-palm.x);

  // The hand's five fingers.
  const std::string hand_name = hp + " (id " + std::to_string(id) + ")";
  std::array<const PointableRef*, kFingers> by_type{};
  for (const PointableRef& ref : pointables) {
    const std::string pp = Index(FieldPath(frame_path, "pointables"), ref.index);
    if (ref.json == nullptr || !ref.json->is_object()) {
      return InvalidArgument(pp + ": expected an object");
    }
    int64_t finger;
    LEAP_ASSIGN_OR_RETURN(finger, GetInt(*ref.json, pp, "type"));
    if (finger < 0 || finger >= kFingers) {
      return InvalidArgument(FieldPath(pp, "type") + ": " + std::to_string(finger) +
                             " is not a finger type (0 thumb .. 4 pinky)");
    }
    const PointableRef*& slot = by_type[static_cast<size_t>(finger)];
    if (slot != nullptr) {
      return InvalidArgument(hand_name + ": two pointables of finger type " +
                             std::to_string(finger) + " (" + kFingerNames[finger] +
                             "): pointables[" + std::to_string(slot->index) + "] and pointables[" +
                             std::to_string(ref.index) + "]");
    }
    slot = &ref;
  }
  std::array<FingerInput, kFingers> fingers;
  for (size_t f = 0; f < kFingers; ++f) {
    if (by_type[f] == nullptr) {
      return InvalidArgument(hand_name + ": no pointable of finger type " + std::to_string(f) +
                             " (" + kFingerNames[f] + ") with handId " + std::to_string(id));
    }
    const std::string pp = Index(FieldPath(frame_path, "pointables"), by_type[f]->index);
    LEAP_ASSIGN_OR_RETURN(fingers[f], ReadFinger(*by_type[f]->json, pp));
  }

  double width_mm;
  if (palm_width) {
    width_mm = *palm_width;
  } else {
    const double span = (fingers[1].mcp - fingers[4].mcp).norm();
    if (span < 1.0) {
      return InvalidArgument(hand_name +
                             ": cannot estimate the palm width: the index and pinky "
                             "mcpPosition are " +
                             Num(span) + " mm apart");
    }
    width_mm = kPalmWidthPerKnuckleSpan * span;
  }

  out.set_side(side);
  out.set_tracker_hand_id(id);
  SetMm(position, out.mutable_palm_position_m());
  SetRotation(palm.x, palm.y, palm.z, out.mutable_palm_orientation());
  SetMm(velocity, out.mutable_palm_velocity_m_s());
  SetVec3(normal, out.mutable_palm_normal());
  SetVec3(direction, out.mutable_direction());
  out.set_grab_strength(grab);
  out.set_pinch_strength(pinch);
  out.set_confidence(confidence);
  out.set_palm_width_m(width_mm / kMmPerM);
  out.set_time_visible_s(time_visible);
  for (size_t f = 0; f < kFingers; ++f) {
    const FingerInput& in = fingers[f];
    Vector3d carp = in.mcp;
    if (in.carp) {
      carp = *in.carp;
    } else if (f != 0) {
      const CarpalOffset& o = kCarpalOffsets[f];
      carp = position + width_mm * (o.forward * -palm.z + o.back * palm.y + o.ulnar * palm.ulnar);
    }
    FillDigit({carp, in.mcp, in.pip, in.dip, in.tip}, in, palm, out.add_digits());
  }
  return out;
}

}  // namespace democap::leap
