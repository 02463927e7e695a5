// Deciding grasps (capture framework §II-E; DESIGN "Grasp"). Per hand and
// part, each tick's finger contacts are classified as grasping or not, and
// the state only changes after kHysteresisFrames consecutive frames agree.
#pragma once

#include <array>

#include <Eigen/Core>

namespace democap::scene {

// 5 frames in a row to grasp and 5 to release (capture framework §II-E).
inline constexpr int kHysteresisFrames = 5;

// Contacts of one hand with one part this tick. Index: Finger (thumb..pinky, palm).
struct HandPartContacts {
  std::array<bool, 6> touching{};
  // Sum of the contact normals per segment, world frame, pointing from the
  // part towards the finger; zero when not touching. Zeroed explicitly: an
  // Eigen vector's default constructor leaves it uninitialised, `{}` too.
  std::array<Eigen::Vector3d, 6> normal = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                           Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                           Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  bool any() const {
    for (bool t : touching)
      if (t) return true;
    return false;
  }
};

// The Interaction Engine's heuristic: the thumb or the palm on one side and
// at least one other finger on the opposing side (their mean contact normals
// more than 90° apart), so a finger resting on top of a part is no grasp.
bool ComputedAsGrasping(const HandPartContacts& contacts);

// The 5-frame hysteresis of one hand on one part.
class GraspHysteresis {
 public:
  // Feeds this tick's classification; returns true when the state changed
  // on this frame (the kHysteresisFrames-th consecutive disagreeing frame).
  bool Update(bool grasping_now);
  bool grasped() const { return grasped_; }
  int run() const { return run_; }
  bool operator==(const GraspHysteresis&) const = default;

 private:
  bool grasped_ = false;
  int run_ = 0;  // consecutive frames disagreeing with grasped_
};

}  // namespace democap::scene
