#include "server/core/csv_export.h"

#include <array>
#include <cstdio>

namespace democap::core {
namespace {

constexpr std::array<const char*, 2> kSides = {"left", "right"};
constexpr std::array<const char*, 5> kDigits = {"thumb", "index", "middle", "ring", "pinky"};
constexpr std::array<const char*, 4> kBones = {"metacarpal", "proximal", "intermediate", "distal"};
constexpr std::array<const char*, 6> kContacts = {"thumb", "index", "middle",
                                                  "ring",  "pinky", "palm"};
constexpr std::array<const char*, 7> kPose = {"x", "y", "z", "qw", "qx", "qy", "qz"};

void Num(std::string* out, double v) {
  char buf[32];
  int n = std::snprintf(buf, sizeof buf, ",%.6f", v);
  out->append(buf, n);
}

void Pose(std::string* out, const democap::v1::Vec3& p, const democap::v1::Quat& q) {
  for (double v : {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()}) Num(out, v);
}

void Empty(std::string* out, size_t n) { out->append(n, ','); }

const char* Holder(democap::v1::GraspHolder h) {
  switch (h) {
    case democap::v1::GRASP_HOLDER_LEFT:
      return "left";
    case democap::v1::GRASP_HOLDER_RIGHT:
      return "right";
    case democap::v1::GRASP_HOLDER_BOTH:
      return "both";
    default:
      return "none";
  }
}

constexpr size_t kHandColumns =
    1 + kPose.size() + kDigits.size() * kBones.size() * kPose.size() + kContacts.size();
// Per side, after the parts (issue 14): mode, tracked palm pose, target distance.
constexpr size_t kMappingColumns = 1 + kPose.size() + 1;

const democap::v1::HandState* HandOf(const democap::v1::Frame& frame, democap::v1::HandSide side) {
  for (const auto& h : frame.hands())
    if (h.hand().side() == side) return &h;
  return nullptr;
}

}  // namespace

CsvExporter::CsvExporter(std::vector<std::string> parts) : parts_(std::move(parts)) {}

size_t CsvExporter::columns() const {
  return 2 + kSides.size() * kHandColumns + parts_.size() * (kPose.size() + 1) +
         kSides.size() * kMappingColumns;
}

std::string CsvExporter::Header() const {
  std::string h = "time_s,tick";
  for (const char* side : kSides) {
    h += std::string(",") + side + "_tracked";
    for (const char* c : kPose) h += std::string(",") + side + "_palm_" + c;
    for (const char* d : kDigits)
      for (const char* b : kBones)
        for (const char* c : kPose) h += std::string(",") + side + "_" + d + "_" + b + "_" + c;
    for (const char* f : kContacts) h += std::string(",") + side + "_contact_" + f;
  }
  for (const auto& p : parts_) {
    for (const char* c : kPose) h += "," + p + "_" + c;
    h += "," + p + "_grasped";
  }
  for (const char* side : kSides) {
    h += std::string(",") + side + "_mode";
    for (const char* c : kPose) h += std::string(",") + side + "_tracked_palm_" + c;
    h += std::string(",") + side + "_target_distance";
  }
  h += '\n';
  return h;
}

std::string CsvExporter::Row(const democap::v1::Frame& frame) const {
  std::string r;
  char buf[48];
  r.append(buf, std::snprintf(buf, sizeof buf, "%.3f,%lld", frame.time_us() / 1e6,
                              static_cast<long long>(frame.tick())));
  for (int s = 0; s < 2; ++s) {
    const auto side = s == 0 ? democap::v1::HAND_SIDE_LEFT : democap::v1::HAND_SIDE_RIGHT;
    const democap::v1::HandState* hs = HandOf(frame, side);
    if (!hs) {
      r += ",0";
      Empty(&r, kHandColumns - 1);
      continue;
    }
    const auto& hand = hs->hand();
    r += ",1";
    Pose(&r, hand.palm_position_m(), hand.palm_orientation());
    for (int d = 0; d < 5; ++d)
      for (int b = 0; b < 4; ++b) {
        if (d < hand.digits_size() && b < hand.digits(d).bones_size()) {
          const auto& bone = hand.digits(d).bones(b);
          Pose(&r, bone.next_joint_m(), bone.rotation());
        } else {
          Empty(&r, kPose.size());
        }
      }
    for (size_t f = 0; f < kContacts.size(); ++f) {
      bool touching = false;
      for (const auto& c : hs->contacts())
        if (static_cast<size_t>(c.finger()) == f && c.parts_size() > 0) touching = true;
      r += touching ? ",1" : ",0";
    }
  }
  for (const auto& name : parts_) {
    const democap::v1::PartState* ps = nullptr;
    for (const auto& p : frame.parts())
      if (p.instance() == name) ps = &p;
    if (!ps) {
      Empty(&r, kPose.size() + 1);
      continue;
    }
    Pose(&r, ps->pose().position_m(), ps->pose().orientation());
    r += ',';
    r += Holder(ps->grasped_by());
  }
  for (auto side : {democap::v1::HAND_SIDE_LEFT, democap::v1::HAND_SIDE_RIGHT}) {
    const democap::v1::HandState* hs = HandOf(frame, side);
    if (!hs) {
      Empty(&r, kMappingColumns);
      continue;
    }
    // Without a mapping the tracked hand is the virtual one.
    const auto& tracked = hs->has_tracked() ? hs->tracked() : hs->hand();
    r += hs->mode() == democap::v1::HAND_CONTROL_MODE_VELOCITY ? ",velocity" : ",position";
    Pose(&r, tracked.palm_position_m(), tracked.palm_orientation());
    if (hs->has_tracked() && hs->target_distance_m() >= 0)
      Num(&r, hs->target_distance_m());
    else
      r += ',';
  }
  r += '\n';
  return r;
}

}  // namespace democap::core
