// What the demonstrator knows of the live session: the latest part states and
// the events of its Subscribe stream (ASSEMBLED, SCREW_PROGRESS, SCREW_DONE,
// REFUSED), for closing the loop on what the server decided. Internal to
// clients/synthetic.
//
// Thread-safe: the subscription thread calls OnUpdate while the
// demonstration's thread reads.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "clients/synthetic/planner.h"
#include "democap/v1/viewer.pb.h"

namespace democap::synthetic::internal {

// A hand as the last update showed it, with the session's hand mapping
// (docs/hand-mapping.md): where its virtual palm is, where its tracked palm
// was, its mode and the velocity mode's neutral point (world).
struct ObservedHand {
  Eigen::Vector3d virtual_palm_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d tracked_palm_m = Eigen::Vector3d::Zero();
  democap::v1::HandControlMode mode = democap::v1::HAND_CONTROL_MODE_POSITION;
  Eigen::Vector3d neutral_m = Eigen::Vector3d::Zero();
  int64_t tick = -1;
};

class LiveState {
 public:
  void OnUpdate(const democap::v1::SceneUpdate& u);

  // The part's last pose into *out; false (out untouched) before it was seen.
  bool Pose(const std::string& part, Eigen::Isometry3d* out) const;
  bool HeldBy(const std::string& part, democap::v1::HandSide side) const;
  // ASSEMBLED seen, or the two parts already one body (a dropped update
  // may have carried the event).
  bool Assembled(const Mate& m) const;
  bool Inserted(const Mate& m) const;  // a SCREW_PROGRESS of the mate seen
  // The other parts of `part`'s rigid body (an assembled sub-assembly).
  std::vector<std::string> BodyMates(const std::string& part) const;
  double Advance(const Mate& m) const;  // the last SCREW_PROGRESS value, 0 before one
  bool ScrewDone(const Mate& m) const;
  // The first REFUSED since the last call ("" if none); forgets the others.
  std::string TakeRefusal();
  // The fingers touching parts at the last update, "thumb-cube, palm-cube".
  std::string Contacts() const;
  // The hand of `side` at the last update that showed it mapped; false
  // before one (or in a session without a mapping).
  bool Hand(democap::v1::HandSide side, ObservedHand* out) const;

 private:
  mutable std::mutex mu_;  // guards everything below
  std::map<std::string, democap::v1::PartState> parts_;
  std::set<std::string> assembled_, screw_done_, inserted_;
  std::map<std::string, double> advance_;  // last SCREW_PROGRESS value per mate
  std::vector<std::string> refused_;
  std::string contacts_;
  std::map<int, ObservedHand> hands_;  // by HandSide
};

}  // namespace democap::synthetic::internal
