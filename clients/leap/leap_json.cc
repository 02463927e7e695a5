#include "clients/leap/leap_json.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <utility>

namespace democap::leap {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using nlohmann::json;

#define LEAP_CONCAT_INNER(a, b) a##b
#define LEAP_CONCAT(a, b) LEAP_CONCAT_INNER(a, b)
#define LEAP_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
// `lhs = value of expr`, or returns expr's Status from the enclosing function.
#define LEAP_ASSIGN_OR_RETURN(lhs, expr) \
  LEAP_ASSIGN_OR_RETURN_IMPL(LEAP_CONCAT(leap_result_, __LINE__), lhs, expr)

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
// Leap prints unit vectors with 6 significant digits; anything further off is
// not a direction.
constexpr double kUnitTolerance = 1e-3;

std::string Cat(std::string_view a, std::string_view b) {
  std::string s(a);
  s += b;
  return s;
}

std::string FieldPath(std::string_view path, std::string_view key) {
  return Cat(Cat(path, "."), key);
}

std::string Index(std::string_view array, size_t i) {
  std::string s(array);
  s += '[';
  s += std::to_string(i);
  s += ']';
  return s;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

Result<const json*> Field(const json& obj, std::string_view path, const char* key) {
  auto it = obj.find(key);
  if (it == obj.end()) return InvalidArgument(FieldPath(path, key) + ": missing");
  return &*it;
}

Result<double> GetNumber(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_number()) {
    return InvalidArgument(FieldPath(path, key) + ": expected a number, got " + v->type_name());
  }
  const double d = v->get<double>();
  if (!std::isfinite(d)) return InvalidArgument(FieldPath(path, key) + ": not finite");
  return d;
}

// A number in [0, 1] (strengths, confidence).
Result<double> GetFraction(const json& obj, std::string_view path, const char* key) {
  double d;
  LEAP_ASSIGN_OR_RETURN(d, GetNumber(obj, path, key));
  if (d < 0.0 || d > 1.0) {
    return InvalidArgument(FieldPath(path, key) + ": " + Num(d) + " is outside [0, 1]");
  }
  return d;
}

Result<int64_t> GetInt(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (v->is_number_unsigned()) {
    if (v->get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      return InvalidArgument(FieldPath(path, key) + ": integer too large");
    }
    return static_cast<int64_t>(v->get<uint64_t>());
  }
  if (!v->is_number_integer()) {
    return InvalidArgument(FieldPath(path, key) + ": expected an integer, got " +
                           (v->is_number() ? std::string("a fraction") : v->type_name()));
  }
  return v->get<int64_t>();
}

Result<std::string> GetString(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_string()) {
    return InvalidArgument(FieldPath(path, key) + ": expected a string, got " + v->type_name());
  }
  return v->get<std::string>();
}

Result<bool> GetBool(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_boolean()) {
    return InvalidArgument(FieldPath(path, key) + ": expected true or false, got " +
                           v->type_name());
  }
  return v->get<bool>();
}

Result<Vector3d> GetVec3(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_array() || v->size() != 3) {
    return InvalidArgument(FieldPath(path, key) + ": expected an array of 3 numbers, got " +
                           (v->is_array() ? std::string("an array of ") + std::to_string(v->size())
                                          : std::string(v->type_name())));
  }
  Vector3d out;
  for (size_t i = 0; i < 3; ++i) {
    const json& c = (*v)[i];
    if (!c.is_number()) {
      return InvalidArgument(Index(FieldPath(path, key), i) + ": expected a number, got " +
                             c.type_name());
    }
    out[static_cast<Eigen::Index>(i)] = c.get<double>();
    if (!std::isfinite(out[static_cast<Eigen::Index>(i)])) {
      return InvalidArgument(Index(FieldPath(path, key), i) + ": not finite");
    }
  }
  return out;
}

Result<std::optional<Vector3d>> GetOptionalVec3(const json& obj, std::string_view path,
                                                const char* key) {
  if (!obj.contains(key)) return std::optional<Vector3d>();
  Vector3d v;
  LEAP_ASSIGN_OR_RETURN(v, GetVec3(obj, path, key));
  return std::optional<Vector3d>(v);
}

// A direction: unit length within kUnitTolerance, returned normalised.
Result<Vector3d> GetUnitVec3(const json& obj, std::string_view path, const char* key) {
  Vector3d v;
  LEAP_ASSIGN_OR_RETURN(v, GetVec3(obj, path, key));
  const double n = v.norm();
  if (std::abs(n - 1.0) > kUnitTolerance) {
    return InvalidArgument(FieldPath(path, key) + ": not a unit vector (length " + Num(n) + ")");
  }
  return Vector3d(v / n);
}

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

// A hand's samples whose timeVisible is the device clock (see docs/leap.md)
// get the time visible of the nearest genuine sample of the same tracker hand,
// advanced by the time between them.
void RepairTimeVisible(std::vector<TimedHandFrame>& frames) {
  struct Sample {
    democap::v1::Hand* hand;
    int64_t t_us;
    double time_visible_s;  // as read
    bool device_clock;
  };
  std::map<int64_t, std::vector<Sample>> by_id;
  for (TimedHandFrame& f : frames) {
    const double device_s = static_cast<double>(f.frame.capture_time_us()) * 1e-6;
    for (democap::v1::Hand& h : *f.frame.mutable_hands()) {
      const double tv = h.time_visible_s();
      // Leap prints 6 significant digits: the device clock to within 5e-6 of itself.
      const bool device = device_s > 0 && std::abs(tv - device_s) <= 1e-5 * device_s;
      by_id[h.tracker_hand_id()].push_back({&h, f.t_us, tv, device});
    }
  }
  for (auto& [id, samples] : by_id) {
    std::vector<size_t> genuine;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!samples[i].device_clock) genuine.push_back(i);
    }
    if (genuine.empty()) continue;
    size_t g = 0;  // genuine[g] is the last genuine sample at or before i, or the first one
    for (size_t i = 0; i < samples.size(); ++i) {
      while (g + 1 < genuine.size() && genuine[g + 1] <= i) ++g;
      if (!samples[i].device_clock) continue;
      size_t ref = genuine[g];
      if (ref < i && g + 1 < genuine.size() &&
          samples[genuine[g + 1]].t_us - samples[i].t_us < samples[i].t_us - samples[ref].t_us) {
        ref = genuine[g + 1];
      }
      const double tv = samples[ref].time_visible_s +
                        static_cast<double>(samples[i].t_us - samples[ref].t_us) * 1e-6;
      samples[i].hand->set_time_visible_s(std::max(0.0, tv));
    }
  }
}

// Builds the document as json::parse does, but keeps the position of any
// failure (json::parse reports a number overflow, e.g. 1e999, without one).
class PositionedDomBuilder {
 public:
  explicit PositionedDomBuilder(json& root) : dom_(root, /*allow_exceptions=*/false) {}

  bool null() { return dom_.null(); }
  bool boolean(bool v) { return dom_.boolean(v); }
  bool number_integer(json::number_integer_t v) { return dom_.number_integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return dom_.number_unsigned(v); }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return dom_.number_float(v, s);
  }
  bool string(json::string_t& v) { return dom_.string(v); }
  bool binary(json::binary_t& v) { return dom_.binary(v); }
  bool start_object(std::size_t n) { return dom_.start_object(n); }
  bool key(json::string_t& v) { return dom_.key(v); }
  bool end_object() { return dom_.end_object(); }
  bool start_array(std::size_t n) { return dom_.start_array(n); }
  bool end_array() { return dom_.end_array(); }
  template <class Exception>
  bool parse_error(std::size_t chars_read, const std::string& /*last_token*/, const Exception& e) {
    failed_ = true;
    chars_read_ = chars_read;
    cause_ = e.what();
    return false;
  }

  bool failed() const { return failed_; }
  size_t chars_read() const { return chars_read_; }
  // nlohmann's message without its "[json.exception.…] " and "parse error at line …: " prefixes.
  std::string cause() const {
    std::string c = cause_;
    if (c.rfind("[json.exception.", 0) == 0 && c.find("] ") != std::string::npos) {
      c.erase(0, c.find("] ") + 2);
    }
    if (c.rfind("parse error at line ", 0) == 0 && c.find(": ") != std::string::npos) {
      c.erase(0, c.find(": ") + 2);
    }
    return c;
  }

 private:
  nlohmann::detail::json_sax_dom_parser<json> dom_;
  bool failed_ = false;
  size_t chars_read_ = 0;
  std::string cause_;
};

Status MalformedJson(std::string_view text, const PositionedDomBuilder& b,
                     const std::string& name) {
  // The parser counts characters read, up to and including the offending one.
  const size_t offset = std::min(b.chars_read() > 0 ? b.chars_read() - 1 : 0, text.size());
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return InvalidArgument(name + ": malformed JSON at byte offset " + std::to_string(offset) +
                         " (line " + std::to_string(line) + ", column " + std::to_string(column) +
                         "): " + b.cause());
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

Result<LeapRecording> ParseLeapJson(std::string_view text, const std::string& name_for_errors) {
  const std::string& name = name_for_errors;
  json doc;
  PositionedDomBuilder builder(doc);
  json::sax_parse(text.begin(), text.end(), &builder);
  if (builder.failed()) return MalformedJson(text, builder, name);
  if (!doc.is_object()) {
    return InvalidArgument(name + ": expected a JSON object with \"frames\", got " +
                           doc.type_name());
  }
  auto frames_it = doc.find("frames");
  if (frames_it == doc.end()) {
    return InvalidArgument(name + ": \"frames\" is missing (not a Leap recording?)");
  }
  const json& frames = *frames_it;
  if (!frames.is_array()) {
    return InvalidArgument(name + ": frames: expected an array, got " + frames.type_name());
  }
  if (frames.empty()) return InvalidArgument(name + ": frames: empty");

  LeapRecording rec;
  rec.path = name;
  rec.frames.reserve(frames.size());
  int64_t first_ts = 0, prev_ts = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const json& frame = frames[i];
    const std::string fp = Index(name + ": frames", i);
    if (!frame.is_object()) {
      return InvalidArgument(fp + ": expected an object, got " + frame.type_name());
    }
    int64_t ts;
    LEAP_ASSIGN_OR_RETURN(ts, GetInt(frame, fp, "timestamp"));
    if (i == 0) {
      first_ts = ts;
    } else if (ts <= prev_ts) {
      return InvalidArgument(FieldPath(fp, "timestamp") + ": " + std::to_string(ts) +
                             " is not after frames[" + std::to_string(i - 1) + "]'s " +
                             std::to_string(prev_ts));
    }
    prev_ts = ts;

    const json* hands;
    LEAP_ASSIGN_OR_RETURN(hands, Field(frame, fp, "hands"));
    if (!hands->is_array()) {
      return InvalidArgument(FieldPath(fp, "hands") + ": expected an array, got " +
                             hands->type_name());
    }
    if (hands->size() > 2) {
      return InvalidArgument(FieldPath(fp, "hands") + ": " + std::to_string(hands->size()) +
                             " hands; a HandFrame holds at most one per side");
    }
    // Hand ids, to match pointables by handId.
    std::vector<int64_t> ids;
    for (size_t h = 0; h < hands->size(); ++h) {
      const std::string hp = Index(FieldPath(fp, "hands"), h);
      if (!(*hands)[h].is_object()) {
        return InvalidArgument(hp + ": expected an object, got " + (*hands)[h].type_name());
      }
      int64_t id;
      LEAP_ASSIGN_OR_RETURN(id, GetInt((*hands)[h], hp, "id"));
      for (size_t k = 0; k < ids.size(); ++k) {
        if (ids[k] == id) {
          return InvalidArgument(FieldPath(hp, "id") + ": " + std::to_string(id) +
                                 " is also hands[" + std::to_string(k) + "]'s id");
        }
      }
      ids.push_back(id);
    }
    std::vector<std::vector<PointableRef>> per_hand(ids.size());
    if (!ids.empty()) {
      const json* pointables;
      LEAP_ASSIGN_OR_RETURN(pointables, Field(frame, fp, "pointables"));
      if (!pointables->is_array()) {
        return InvalidArgument(FieldPath(fp, "pointables") + ": expected an array, got " +
                               pointables->type_name());
      }
      for (size_t k = 0; k < pointables->size(); ++k) {
        const json& p = (*pointables)[k];
        const std::string pp = Index(FieldPath(fp, "pointables"), k);
        if (!p.is_object()) {
          return InvalidArgument(pp + ": expected an object, got " + p.type_name());
        }
        // Tools (pens, sticks) are pointables too, but not fingers.
        if (p.contains("tool")) {
          bool tool;
          LEAP_ASSIGN_OR_RETURN(tool, GetBool(p, pp, "tool"));
          if (tool) continue;
        }
        int64_t hand_id;
        LEAP_ASSIGN_OR_RETURN(hand_id, GetInt(p, pp, "handId"));
        for (size_t h = 0; h < ids.size(); ++h) {
          if (ids[h] == hand_id) per_hand[h].push_back({&p, k});
        }
        // A pointable of no listed hand (a lone finger, an old frame's) is ignored.
      }
    }

    TimedHandFrame out;
    out.t_us = ts - first_ts;
    out.frame.set_sequence(i);
    out.frame.set_capture_time_us(ts);
    for (size_t h = 0; h < ids.size(); ++h) {
      democap::v1::Hand hand;
      LEAP_ASSIGN_OR_RETURN(hand, ConvertHand((*hands)[h], per_hand[h], fp, h));
      for (const democap::v1::Hand& other : out.frame.hands()) {
        if (other.side() == hand.side()) {
          return InvalidArgument(Index(FieldPath(fp, "hands"), h) + ": a second " +
                                 (hand.side() == democap::v1::HAND_SIDE_LEFT ? "left" : "right") +
                                 " hand; a HandFrame holds at most one per side");
        }
      }
      *out.frame.add_hands() = std::move(hand);
    }
    rec.max_hands = std::max(rec.max_hands, out.frame.hands_size());
    rec.frames.push_back(std::move(out));
  }
  RepairTimeVisible(rec.frames);
  rec.duration_us = rec.frames.back().t_us;
  return rec;
}

Result<LeapRecording> LoadLeapJson(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) return NotFound(path + ": no such file");
  if (!std::filesystem::is_regular_file(status)) {
    return IoError(path + ": not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path + ": read failed: " + std::strerror(errno));
  Result<LeapRecording> rec = ParseLeapJson(text.str(), path);
  if (rec.ok()) rec->path = path;
  return rec;
}

}  // namespace democap::leap
