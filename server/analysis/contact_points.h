// Where on a part a finger touches it: the point of the part's triangle mesh
// nearest to the finger's surface, with the gap between the two (workcell
// paper §4 step 2: the grasp's contact points, in the part's frame).
//
// A finger is the chain of its bones as the scene models them: capsules
// between the joints, radius max(4 mm, width / 2); the palm a box of
// palm width × 24 mm × 90 mm (server/scene/physics_scene.cc, UpdateHand).
// The scene reports which finger touches which part, not where: a touch is a
// capsule within 1 mm of a collider sphere (2 mm spheres, each tangent to the
// mesh from inside), or within the fast collider's Poisson radius while the
// part is held, so the finger's surface lies within a few millimetres of the
// mesh there, and the nearest mesh point is where it touches.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "server/common/status.h"

namespace democap::analysis {

// A part class's triangle mesh in its class frame (GetAssembly's
// vertices_m and indices), metres.
struct PartMesh {
  std::vector<Eigen::Vector3d> vertices_m;
  std::vector<uint32_t> indices;  // 3 per triangle
};

// A segment a–b swept by a sphere of `radius_m` (a = b: a sphere).
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

// The point of triangle (a, b, c) nearest to p (Ericson, Real-Time Collision
// Detection §5.1.5: by the Voronoi region of p). Degenerate triangles work.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

struct MeshContact {
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  // on the mesh, the mesh's frame
  // Distance from point_m to the nearest capsule's surface: the capsule's
  // axis distance minus its radius, negative when the point is inside it.
  double gap_m = 0;
};

// The mesh point nearest to the union of the capsules (all in the mesh's
// frame), by the least capsule gap. Exact per capsule and triangle: the
// distance from a point moving along a segment to a triangle is convex in the
// segment's parameter, minimised by golden-section search to 1e-7 of the
// segment. InvalidArgument when the mesh has no triangles, an index is out
// of range or there are no capsules. Pure function; any thread.
Result<MeshContact> NearestMeshContact(const PartMesh& mesh, const std::vector<Capsule>& capsules);

}  // namespace democap::analysis
