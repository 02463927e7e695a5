#include "server/scene/scene_contacts.h"

#include <algorithm>

namespace democap::scene {
namespace {

// A sphere of `level` touches a bone when the gap between their surfaces is
// at most `tolerance`; the finger's normal sums the directions from the
// touching spheres' centres to the bone (from the part towards the hand).
// The fast level's tolerance, its Poisson radius (~half its sphere
// spacing), covers the gaps a fingertip can sit in between 200 spheres:
// without it a steady grasp would flicker and release (the Interaction
// Engine likewise releases at a larger distance than it grasps).
// A part whose centres' bounding sphere misses the hand's bounding box is
// skipped whole; spheres outside that box, and bones whose own box misses
// the sphere, are skipped before any distance is computed. (Skipping only
// what the box test would refuse, so the contacts are the same.)
void LevelContacts(const SceneState& state, int part, const PartClassModel& cls,
                   const geometry::PointCollider& level, double tolerance,
                   std::array<HandPartContacts, 2>* out) {
  const Eigen::Isometry3d T = PartPose(state, part);
  const Eigen::Vector3d centre = T * cls.centres_centre_m;
  const double reach = level.radius_m + tolerance;
  for (int side = 0; side < 2; ++side) {
    if (!state.hands[side]) continue;
    const HandGeometry& hg = *state.hands[side];
    // Each bone's box, grown by the sphere radius and the tolerance.
    std::array<Eigen::AlignedBox3d, kBonesPerHand> box;
    Eigen::AlignedBox3d hand;
    for (int i = 0; i < kBonesPerHand; ++i) {
      if (!hg.present[i]) continue;
      Eigen::Vector3d ext;
      Eigen::Vector3d lo, hi;
      if (i == kPalmBone) {
        ext = hg.T_world_palm.rotation().cwiseAbs() * hg.palm_half_m;
        lo = hg.T_world_palm.translation() - ext;
        hi = hg.T_world_palm.translation() + ext;
      } else {
        ext = Eigen::Vector3d::Constant(hg.radius_m[i]);
        lo = hg.prev_m[i].cwiseMin(hg.next_m[i]) - ext;
        hi = hg.prev_m[i].cwiseMax(hg.next_m[i]) + ext;
      }
      box[i] = Eigen::AlignedBox3d(lo - Eigen::Vector3d::Constant(reach),
                                   hi + Eigen::Vector3d::Constant(reach));
      hand.extend(box[i]);
    }
    if (hand.isEmpty()) continue;
    // 1 µm for the rounding of T * centre against T * local.
    if (hand.exteriorDistance(centre) > cls.centres_radius_m + 1e-6) continue;
    HandPartContacts& c = (*out)[side];
    for (const auto& local : level.centres_m) {
      const Eigen::Vector3d s = T * local;
      if (!hand.contains(s)) continue;
      for (int i = 0; i < kBonesPerHand; ++i) {
        if (!hg.present[i] || !box[i].contains(s)) continue;
        Eigen::Vector3d closest;
        double r;
        if (i == kPalmBone) {
          const Eigen::Vector3d q = hg.T_world_palm.inverse() * s;
          closest = hg.T_world_palm * q.cwiseMax(-hg.palm_half_m).cwiseMin(hg.palm_half_m);
          r = 0;
        } else {
          const Eigen::Vector3d ab = hg.next_m[i] - hg.prev_m[i];
          const double len2 = ab.squaredNorm();
          const double t = len2 > 0 ? std::clamp((s - hg.prev_m[i]).dot(ab) / len2, 0.0, 1.0) : 0.0;
          closest = hg.prev_m[i] + t * ab;
          r = hg.radius_m[i];
        }
        const Eigen::Vector3d d = closest - s;
        const double gap = d.norm() - r - level.radius_m;
        if (gap > tolerance) continue;
        const int f = FingerOfBone(i);
        c.touching[f] = true;
        if (d.norm() > 0) c.normal[f] += d.normalized();
      }
    }
  }
}

}  // namespace

PartContacts QueryContacts(const PhysicsAssemblyModel& model, const PhysicsOptions& options,
                           const SceneState& state) {
  PartContacts contacts(state.parts.size());
  for (size_t i = 0; i < state.parts.size(); ++i) {
    const PartClassModel& cls = model.classes[model.instances[i].part_class];
    const int part = static_cast<int>(i);
    if (state.bodies[state.parts[i].body].grasped())
      LevelContacts(state, part, cls, *cls.fast, cls.fast->poisson_radius_m, &contacts[i]);
    else
      LevelContacts(state, part, cls, *cls.accurate, options.touch_distance_m, &contacts[i]);
  }
  return contacts;
}

}  // namespace democap::scene
