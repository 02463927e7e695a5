// The point collider (capture framework §II-E): a part's collision shape as a
// compound of equal small spheres that follows the mesh surface.
//
//   1. Poisson-disk samples V_i on the surface: Yuksel's weighted sample
//      elimination (2015) of 5·count candidates drawn uniformly by area.
//   2. Normal N_i: the outward face normal of the sample's triangle.
//   3. Centre V_i' = V_i − N_i·r, then a clearance correction: within r of a
//      convex edge or corner that centre is closer than r to the neighbouring
//      face, so its sphere would poke through it by up to r and the collider
//      would be larger than the mesh — what step 3 is meant to prevent. Such
//      centres are pushed further in until they are r from the whole surface
//      (never outside it). Where the part is thinner than 2r no point has
//      clearance r; the centre then sits midway and min_clearance_m < r says so.
//
// Two levels per part (§II-E): kAccuratePointCount spheres while free (finger
// contact), kFastPointCount while grasped (part–part contact). Results depend
// only on the mesh and the options, bit for bit: a seeded std::mt19937_64,
// fixed tie-breaks, no threads, no hash-order iteration, no std::pow.
// See docs/point-collider.md.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "server/common/status.h"
#include "server/geometry/mesh.h"

class btCompoundShape;
class btSphereShape;

namespace democap::geometry {

// Sphere counts of the two levels and the sphere radius, §II-E.
inline constexpr int kAccuratePointCount = 1000;
inline constexpr int kFastPointCount = 200;
inline constexpr double kDefaultSphereRadiusM = 0.002;
// Candidates per kept sample (the 5×). Measured relative radius
// ρ = closest pair / (2·r_max) on a unit square: 0.54 at 2×, 0.70 at 5×,
// 0.75 at 10×, 0.78 at 20× (docs/point-collider.md), at proportional cost.
inline constexpr int kCandidatesPerSample = 5;
// Upper bound on count (5× as many candidates are held in memory).
inline constexpr int kMaxPointCount = 200000;
// Bumped whenever the algorithm changes its output; part of every cache key,
// so stale disk caches are ignored.
inline constexpr uint32_t kPointColliderVersion = 1;

struct PointColliderOptions {
  int count = kAccuratePointCount;  // spheres, 1 ... kMaxPointCount
  double sphere_radius_m = kDefaultSphereRadiusM;
  uint64_t seed = 1;  // of the candidate sampling

  auto operator<=>(const PointColliderOptions&) const = default;
};

struct PointCollider {
  // Per sphere i, all in the mesh frame:
  std::vector<Eigen::Vector3d> centres_m;         // sphere centres V_i'
  std::vector<Eigen::Vector3d> normals;           // unit outward normal N_i at V_i
  std::vector<Eigen::Vector3d> surface_points_m;  // the Poisson-disk samples V_i
  double radius_m = 0.0;                          // every sphere's radius r
  // r_max = sqrt(A / (2·sqrt(3)·count)): the ideal Poisson-disk radius for
  // count samples on area A (ideal samples are 2·r_max apart).
  double poisson_radius_m = 0.0;
  // Achieved: smallest distance between two samples V_i (+inf if none are
  // closer than 2·r_max, e.g. count == 1).
  double min_sample_distance_m = 0.0;
  // Smallest distance from a centre to the mesh surface; radius_m (to rounding)
  // unless some feature is thinner than 2r, where spheres protrude by
  // radius_m − min_clearance_m.
  double min_clearance_m = 0.0;
  // True when the mesh was closed, so that normals are outward (corrected for
  // an inward-wound mesh) and centres inside. For an open mesh the winding is
  // taken as given and "inward" means against the face normal.
  bool closed_mesh = false;

  bool operator==(const PointCollider&) const = default;
};

// InvalidArgument naming the field when count is outside 1 ... kMaxPointCount
// or sphere_radius_m is not finite and positive.
Status ValidatePointColliderOptions(const PointColliderOptions& options);

// Builds the collider. InvalidArgument for a mesh ValidateMesh rejects or
// options ValidatePointColliderOptions rejects. Single-threaded, about 17 ms
// for 1000 spheres on a 10,000-triangle mesh (docs/point-collider.md).
// Callable from any thread.
Result<PointCollider> BuildPointCollider(const TriangleMesh& mesh,
                                         const PointColliderOptions& options);

// A Bullet compound of collider.centres_m.size() spheres of radius_m, all
// children sharing one btSphereShape. Owns both: the compound holds raw
// pointers to its child, so they live and die together here (the child is
// destroyed after the compound). Movable, not copyable; shape() stays valid
// across moves. Bullet does not copy shapes into collision objects: keep this
// alive as long as any btCollisionObject uses shape(). A shape may be shared
// by several bodies of one world; Bullet does not document concurrent use from
// worlds stepped on different threads, so build one per world (cheap).
class PointColliderShape {
 public:
  // Children at T_body_mesh · centre, e.g. to express them in a body frame at
  // the centre of mass.
  PointColliderShape(const PointCollider& collider, const Eigen::Isometry3d& T_body_mesh);
  ~PointColliderShape();
  PointColliderShape(PointColliderShape&&) noexcept;
  PointColliderShape& operator=(PointColliderShape&&) noexcept;
  PointColliderShape(const PointColliderShape&) = delete;
  PointColliderShape& operator=(const PointColliderShape&) = delete;

  btCompoundShape* shape() const { return compound_.get(); }
  const btSphereShape& sphere() const { return *sphere_; }

 private:
  std::unique_ptr<btSphereShape> sphere_;      // declared first: destroyed last
  std::unique_ptr<btCompoundShape> compound_;  // children point at *sphere_
};

// Children in the mesh frame (T_body_mesh = identity).
std::unique_ptr<PointColliderShape> MakeCompoundShape(const PointCollider& collider);
std::unique_ptr<PointColliderShape> MakeCompoundShape(const PointCollider& collider,
                                                      const Eigen::Isometry3d& T_body_mesh);

}  // namespace democap::geometry
