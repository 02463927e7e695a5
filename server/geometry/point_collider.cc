#include "server/geometry/point_collider.h"

#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "server/geometry/mesh_bvh_internal.h"
#include "server/geometry/sample_elimination_internal.h"

namespace democap::geometry {
namespace {

// Clearance correction (step 3): stop within this fraction of r, give up
// after this many pushes, halve a rejected push at most this often.
constexpr double kClearanceTolerance = 1e-6;
constexpr int kMaxClearancePushes = 32;
constexpr int kMaxPushHalvings = 8;
// Segment parameters below this are the start point itself, not a crossing.
constexpr double kMinHitParameter = 1e-9;

// [0, 1) from the top 53 bits: std::uniform_real_distribution is not
// specified bit for bit, this is.
double Uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct Surface {
  std::vector<double> cumulative_area;   // by triangle
  std::vector<Eigen::Vector3d> normals;  // unit, outward when closed; zero for no area
};

Surface DescribeSurface(const TriangleMesh& mesh, bool flip) {
  Surface s;
  s.cumulative_area.reserve(mesh.triangles.size());
  s.normals.reserve(mesh.triangles.size());
  double total = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices_m[t[0]];
    const Eigen::Vector3d cross = (mesh.vertices_m[t[1]] - a).cross(mesh.vertices_m[t[2]] - a);
    const double norm = cross.norm();
    total += 0.5 * norm;
    s.cumulative_area.push_back(total);
    s.normals.push_back(norm > 0.0 ? Eigen::Vector3d((flip ? -1.0 : 1.0) * cross / norm)
                                   : Eigen::Vector3d::Zero());
  }
  return s;
}

struct Candidates {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> triangles;
};

// Uniform by area: triangle by inverse CDF of the cumulative areas (a triangle
// without area has an empty interval and is never chosen), then a uniform
// point of it by folding the unit square onto the triangle.
Candidates SampleUniformly(const TriangleMesh& mesh, const Surface& surface, int count,
                           uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double total = surface.cumulative_area.back();
  Candidates c;
  c.points.reserve(count);
  c.triangles.reserve(count);
  for (int k = 0; k < count; ++k) {
    const double x = Uniform01(rng) * total;
    const auto it =
        std::upper_bound(surface.cumulative_area.begin(), surface.cumulative_area.end(), x);
    const int t = static_cast<int>(
        std::min<ptrdiff_t>(it - surface.cumulative_area.begin(),
                            static_cast<ptrdiff_t>(surface.cumulative_area.size()) - 1));
    double u = Uniform01(rng);
    double v = Uniform01(rng);
    if (u + v > 1.0) {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d& a = mesh.vertices_m[tri[0]];
    c.points.push_back(a + u * (mesh.vertices_m[tri[1]] - a) + v * (mesh.vertices_m[tri[2]] - a));
    c.triangles.push_back(t);
  }
  return c;
}

struct Placement {
  Eigen::Vector3d centre;
  double clearance;
};

// Step 3 with the clearance correction (see point_collider.h). Every accepted
// move keeps the centre on the inner side (the segment moved along crosses no
// triangle) and strictly increases its distance to the surface, which, the
// distance being 1-Lipschitz, never exceeds r.
Placement PlaceCentre(const internal::TriangleBvh& bvh, const Surface& surface,
                      const Eigen::Vector3d& v, const Eigen::Vector3d& n, int triangle, double r) {
  // Where the part is thinner than 2r, start midway through it.
  double depth = r;
  if (const auto hit = bvh.FirstHit(v, v - 2.0 * r * n, kMinHitParameter, triangle)) {
    depth = std::min(r, *hit * r);
  }
  Eigen::Vector3d c = v - depth * n;
  const double search = r * (1.0 + 1e-3);
  internal::TriangleBvh::Nearest near = bvh.Closest(c, search);
  if (near.triangle < 0) return {c, r};  // cannot happen: v is within depth <= r
  for (int push = 0; push < kMaxClearancePushes; ++push) {
    if (near.distance_m >= r * (1.0 - kClearanceTolerance)) break;
    const Eigen::Vector3d away = near.distance_m > kMinHitParameter * r
                                     ? Eigen::Vector3d((c - near.point_m) / near.distance_m)
                                     : Eigen::Vector3d(-surface.normals[near.triangle]);
    double step = r - near.distance_m;
    bool moved = false;
    for (int halving = 0; halving <= kMaxPushHalvings && !moved; ++halving, step *= 0.5) {
      const Eigen::Vector3d next = c + step * away;
      if (bvh.FirstHit(c, next, kMinHitParameter, -1)) continue;
      const internal::TriangleBvh::Nearest next_near = bvh.Closest(next, search);
      if (next_near.triangle < 0 || next_near.distance_m <= near.distance_m) continue;
      c = next;
      near = next_near;
      moved = true;
    }
    if (!moved) break;
  }
  return {c, near.distance_m};
}

}  // namespace

Status ValidatePointColliderOptions(const PointColliderOptions& options) {
  if (options.count < 1 || options.count > kMaxPointCount) {
    return InvalidArgument("point collider: count must be in 1.." + std::to_string(kMaxPointCount) +
                           ", got " + std::to_string(options.count));
  }
  if (!std::isfinite(options.sphere_radius_m) || options.sphere_radius_m <= 0.0) {
    std::ostringstream s;
    s << "point collider: sphere_radius_m must be finite and positive, got "
      << options.sphere_radius_m;
    return InvalidArgument(s.str());
  }
  return Status::Ok();
}

Result<PointCollider> BuildPointCollider(const TriangleMesh& mesh,
                                         const PointColliderOptions& options) {
  DEMOCAP_RETURN_IF_ERROR(ValidatePointColliderOptions(options));
  DEMOCAP_RETURN_IF_ERROR(ValidateMesh(mesh, "point collider: mesh"));
  const double r = options.sphere_radius_m;

  PointCollider collider;
  collider.radius_m = r;
  collider.closed_mesh = AnalyzeTopology(mesh).closed();
  const bool flip = collider.closed_mesh && SignedVolume(mesh) < 0.0;
  const Surface surface = DescribeSurface(mesh, flip);
  const double area = surface.cumulative_area.back();
  collider.poisson_radius_m = internal::MaxPoissonDiskRadius(area, options.count);

  // Step 1: Poisson-disk samples.
  const Candidates candidates =
      SampleUniformly(mesh, surface, kCandidatesPerSample * options.count, options.seed);
  const std::vector<int> kept = internal::EliminateSamples(candidates.points, options.count, area);

  // Steps 2 and 3.
  const internal::TriangleBvh bvh(mesh);
  collider.min_clearance_m = r;
  collider.centres_m.reserve(kept.size());
  collider.normals.reserve(kept.size());
  collider.surface_points_m.reserve(kept.size());
  for (const int k : kept) {
    const int t = candidates.triangles[k];
    const Eigen::Vector3d& v = candidates.points[k];
    const Eigen::Vector3d& n = surface.normals[t];
    const Placement placed = PlaceCentre(bvh, surface, v, n, t, r);
    collider.centres_m.push_back(placed.centre);
    collider.normals.push_back(n);
    collider.surface_points_m.push_back(v);
    collider.min_clearance_m = std::min(collider.min_clearance_m, placed.clearance);
  }
  collider.min_sample_distance_m =
      internal::MinPairDistance(collider.surface_points_m, 2.0 * collider.poisson_radius_m);
  return collider;
}

PointColliderShape::PointColliderShape(const PointCollider& collider,
                                       const Eigen::Isometry3d& T_body_mesh)
    : sphere_(std::make_unique<btSphereShape>(static_cast<btScalar>(collider.radius_m))),
      compound_(std::make_unique<btCompoundShape>(
          /*enableDynamicAabbTree=*/true, static_cast<int>(collider.centres_m.size()))) {
  btTransform child;
  child.setIdentity();
  for (const auto& c : collider.centres_m) {
    const Eigen::Vector3d p = T_body_mesh * c;
    child.setOrigin(btVector3(static_cast<btScalar>(p.x()), static_cast<btScalar>(p.y()),
                              static_cast<btScalar>(p.z())));
    compound_->addChildShape(child, sphere_.get());
  }
}

PointColliderShape::~PointColliderShape() = default;
PointColliderShape::PointColliderShape(PointColliderShape&&) noexcept = default;

PointColliderShape& PointColliderShape::operator=(PointColliderShape&& other) noexcept {
  // The compound first: it must never outlive the sphere it points at.
  compound_ = std::move(other.compound_);
  sphere_ = std::move(other.sphere_);
  return *this;
}

std::unique_ptr<PointColliderShape> MakeCompoundShape(const PointCollider& collider) {
  return MakeCompoundShape(collider, Eigen::Isometry3d::Identity());
}

std::unique_ptr<PointColliderShape> MakeCompoundShape(const PointCollider& collider,
                                                      const Eigen::Isometry3d& T_body_mesh) {
  return std::make_unique<PointColliderShape>(collider, T_body_mesh);
}

}  // namespace democap::geometry
