// Bounding-volume hierarchy over a mesh's triangles for the two local queries
// the point collider needs: nearest surface point within a radius, and the
// first crossing of a segment. Built once per BuildPointCollider call; const
// queries are safe from any number of threads.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <optional>
#include <vector>

#include "server/geometry/mesh.h"

namespace democap::geometry::internal {

// Ericson, "Real-Time Collision Detection" (2005) §5.1.5.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

// Möller–Trumbore (JGT 1997), two-sided. The parameter s in [0, 1] of the
// point a + s·(b − a) on triangle (v0, v1, v2), or nullopt. Hits on the
// triangle's edges count (conservative for "does the segment cross").
std::optional<double> IntersectSegmentTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                               const Eigen::Vector3d& v0, const Eigen::Vector3d& v1,
                                               const Eigen::Vector3d& v2);

class TriangleBvh {
 public:
  // Keeps a reference: `mesh` must outlive the tree and not change. Triangles
  // of exactly zero area are left out (they add no surface).
  explicit TriangleBvh(const TriangleMesh& mesh);

  struct Nearest {
    int triangle = -1;  // -1: nothing within the radius
    double distance_m = std::numeric_limits<double>::infinity();
    Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  };
  // The surface point nearest to p at distance <= max_distance_m. Ties go to
  // the first triangle met in a fixed traversal order, so results are
  // reproducible.
  Nearest Closest(const Eigen::Vector3d& p, double max_distance_m) const;

  // Smallest s in (min_s, 1] where a + s·(b − a) meets a triangle other than
  // `skip_triangle` (pass -1 to skip none), or nullopt.
  std::optional<double> FirstHit(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double min_s,
                                 int skip_triangle) const;

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    int left = -1;  // inner node: children; leaf: -1
    int right = -1;
    int first = 0;  // leaf: triangles order_[first, first + count)
    int count = 0;
  };
  int Build(int begin, int end, const std::vector<Eigen::Vector3d>& centroids);

  const Eigen::Vector3d& Corner(int triangle, int k) const {
    return mesh_.vertices_m[mesh_.triangles[triangle][k]];
  }

  const TriangleMesh& mesh_;
  std::vector<int> order_;   // triangle indices, leaf-grouped
  std::vector<Node> nodes_;  // nodes_[0] is the root
};

}  // namespace democap::geometry::internal
