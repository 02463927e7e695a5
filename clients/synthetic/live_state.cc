#include "clients/synthetic/live_state.h"

#include "server/core/transforms.h"

namespace democap::synthetic::internal {

void LiveState::OnUpdate(const democap::v1::SceneUpdate& u) {
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& p : u.frame().parts()) parts_[p.instance()] = p;
  contacts_.clear();
  for (const auto& h : u.frame().hands()) {
    if (!h.has_tracked()) continue;
    ObservedHand& o = hands_[h.hand().side()];
    o.virtual_palm_m = core::ToEigen(h.hand().palm_position_m());
    o.tracked_palm_m = core::ToEigen(h.tracked().palm_position_m());
    o.mode = h.mode();
    o.neutral_m = core::ToEigen(h.neutral_m());
    o.tick = u.frame().tick();
  }
  for (const auto& h : u.frame().hands())
    for (const auto& c : h.contacts())
      for (const auto& part : c.parts()) {
        static const char* kFinger[] = {"thumb", "index", "middle", "ring", "pinky", "palm"};
        const int f = c.finger();
        contacts_ += (contacts_.empty() ? "" : ", ") +
                     std::string(f >= 0 && f < 6 ? kFinger[f] : "?") + "-" + part;
      }
  for (const auto& e : u.frame().events()) {
    if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled_.insert(e.mate());
    if (e.kind() == democap::v1::EVENT_KIND_SCREW_PROGRESS) {
      inserted_.insert(e.mate());
      advance_[e.mate()] = e.value();
    }
    if (e.kind() == democap::v1::EVENT_KIND_SCREW_DONE)
      screw_done_.insert(e.mate().empty() ? e.part() : e.mate());
    if (e.kind() == democap::v1::EVENT_KIND_REFUSED)
      refused_.push_back(e.detail().empty() ? e.part() + " + " + e.other_part() : e.detail());
  }
}

bool LiveState::Pose(const std::string& part, Eigen::Isometry3d* out) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = parts_.find(part);
  if (it == parts_.end()) return false;
  *out = core::ToEigen(it->second.pose());
  return true;
}

bool LiveState::HeldBy(const std::string& part, democap::v1::HandSide side) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = parts_.find(part);
  if (it == parts_.end()) return false;
  const auto g = it->second.grasped_by();
  const auto mine = side == democap::v1::HAND_SIDE_LEFT ? democap::v1::GRASP_HOLDER_LEFT
                                                        : democap::v1::GRASP_HOLDER_RIGHT;
  return g == mine || g == democap::v1::GRASP_HOLDER_BOTH;
}

bool LiveState::Assembled(const Mate& m) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (assembled_.count(m.name)) return true;
  auto a = parts_.find(m.part_a), b = parts_.find(m.part_b);
  return !m.threaded && a != parts_.end() && b != parts_.end() && !a->second.body().empty() &&
         a->second.body() == b->second.body();
}

bool LiveState::Inserted(const Mate& m) const {
  std::lock_guard<std::mutex> lock(mu_);
  return inserted_.count(m.name) > 0;
}

std::vector<std::string> LiveState::BodyMates(const std::string& part) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> out;
  auto it = parts_.find(part);
  if (it == parts_.end() || it->second.body().empty()) return out;
  for (const auto& [name, state] : parts_)
    if (name != part && state.body() == it->second.body()) out.push_back(name);
  return out;
}

double LiveState::Advance(const Mate& m) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = advance_.find(m.name);
  return it == advance_.end() ? 0.0 : it->second;
}

bool LiveState::ScrewDone(const Mate& m) const {
  std::lock_guard<std::mutex> lock(mu_);
  return screw_done_.count(m.name) || screw_done_.count(m.part_b);
}

std::string LiveState::TakeRefusal() {
  std::lock_guard<std::mutex> lock(mu_);
  if (refused_.empty()) return "";
  std::string r = refused_.front();
  refused_.clear();
  return r;
}

std::string LiveState::Contacts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return contacts_.empty() ? "none" : contacts_;
}

bool LiveState::Hand(democap::v1::HandSide side, ObservedHand* out) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = hands_.find(side);
  if (it == hands_.end()) return false;
  *out = it->second;
  return true;
}

}  // namespace democap::synthetic::internal
