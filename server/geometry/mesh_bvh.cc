#include <algorithm>
#include <cmath>
#include <numeric>

#include "server/geometry/mesh_bvh_internal.h"

namespace democap::geometry::internal {
namespace {

constexpr int kLeafSize = 4;
// Barycentric slack so that a segment through a shared edge hits at least one
// of the two triangles despite rounding.
constexpr double kBarycentricSlack = 1e-12;

// Slab test of segment a + s·d, s in [s_min, s_max], against the box.
bool SegmentOverlapsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& d, double s_min,
                        double s_max, const Eigen::AlignedBox3d& box) {
  for (int k = 0; k < 3; ++k) {
    const double lo = box.min()[k];
    const double hi = box.max()[k];
    if (d[k] == 0.0) {
      if (a[k] < lo || a[k] > hi) return false;
      continue;
    }
    double t0 = (lo - a[k]) / d[k];
    double t1 = (hi - a[k]) / d[k];
    if (t0 > t1) std::swap(t0, t1);
    s_min = std::max(s_min, t0);
    s_max = std::min(s_max, t1);
    if (s_min > s_max) return false;
  }
  return true;
}

}  // namespace

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

std::optional<double> IntersectSegmentTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                               const Eigen::Vector3d& v0, const Eigen::Vector3d& v1,
                                               const Eigen::Vector3d& v2) {
  const Eigen::Vector3d d = b - a;
  const Eigen::Vector3d e1 = v1 - v0;
  const Eigen::Vector3d e2 = v2 - v0;
  const Eigen::Vector3d pvec = d.cross(e2);
  const double det = e1.dot(pvec);
  // Parallel within rounding: a grazing segment does not cross the plane.
  if (std::abs(det) <= 1e-14 * d.norm() * e1.norm() * e2.norm()) return std::nullopt;
  const double inv = 1.0 / det;
  const Eigen::Vector3d tvec = a - v0;
  const double u = tvec.dot(pvec) * inv;
  if (u < -kBarycentricSlack || u > 1.0 + kBarycentricSlack) return std::nullopt;
  const Eigen::Vector3d qvec = tvec.cross(e1);
  const double v = d.dot(qvec) * inv;
  if (v < -kBarycentricSlack || u + v > 1.0 + kBarycentricSlack) return std::nullopt;
  const double s = e2.dot(qvec) * inv;
  if (s < 0.0 || s > 1.0) return std::nullopt;
  return s;
}

TriangleBvh::TriangleBvh(const TriangleMesh& mesh) : mesh_(mesh) {
  std::vector<Eigen::Vector3d> centroids;
  centroids.reserve(mesh.triangles.size());
  order_.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int i = static_cast<int>(t);
    const Eigen::Vector3d& a = Corner(i, 0);
    const Eigen::Vector3d& b = Corner(i, 1);
    const Eigen::Vector3d& c = Corner(i, 2);
    centroids.push_back((a + b + c) / 3.0);
    if ((b - a).cross(c - a).squaredNorm() > 0.0) order_.push_back(i);
  }
  if (!order_.empty()) {
    // Leaves hold at least 2 of the n triangles (5 splits into 2 + 3), so
    // there are at most n/2 leaves and n nodes.
    nodes_.reserve(order_.size() + 1);
    Build(0, static_cast<int>(order_.size()), centroids);
  }
}

int TriangleBvh::Build(int begin, int end, const std::vector<Eigen::Vector3d>& centroids) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d centroid_box;
  for (int i = begin; i < end; ++i) centroid_box.extend(centroids[order_[i]]);
  Eigen::Index axis;
  const double extent = centroid_box.diagonal().maxCoeff(&axis);
  Eigen::AlignedBox3d box;
  if (end - begin <= kLeafSize || extent <= 0.0) {
    std::sort(order_.begin() + begin, order_.begin() + end);
    for (int i = begin; i < end; ++i) {
      for (int k = 0; k < 3; ++k) box.extend(Corner(order_[i], k));
    }
    // Padded so that rounding in the slab test never culls a touching segment.
    const double pad = 1e-12 * box.diagonal().norm();
    box.min().array() -= pad;
    box.max().array() += pad;
    nodes_[index].box = box;
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  // Median split. Under this total order (index breaks ties) the set of
  // triangles in each half is unique, so the tree does not depend on the
  // standard library's nth_element (leaves are sorted by index, above).
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) {
                     const double ca = centroids[a][axis];
                     const double cb = centroids[b][axis];
                     return ca < cb || (ca == cb && a < b);
                   });
  const int left = Build(begin, mid, centroids);
  const int right = Build(mid, end, centroids);
  nodes_[index].left = left;
  nodes_[index].right = right;
  nodes_[index].box = nodes_[left].box.merged(nodes_[right].box);
  return index;
}

TriangleBvh::Nearest TriangleBvh::Closest(const Eigen::Vector3d& p, double max_distance_m) const {
  Nearest best;
  if (nodes_.empty()) return best;
  double best_d2 = max_distance_m * max_distance_m;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (node.box.squaredExteriorDistance(p) > best_d2) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const int t = order_[i];
        const Eigen::Vector3d q =
            ClosestPointOnTriangle(p, Corner(t, 0), Corner(t, 1), Corner(t, 2));
        const double d2 = (q - p).squaredNorm();
        if (d2 < best_d2 || (best.triangle < 0 && d2 <= best_d2)) {
          best_d2 = d2;
          best.triangle = t;
          best.point_m = q;
        }
      }
      continue;
    }
    // Nearer child on top of the stack so it is searched first.
    const double dl = nodes_[node.left].box.squaredExteriorDistance(p);
    const double dr = nodes_[node.right].box.squaredExteriorDistance(p);
    if (dl <= dr) {
      stack[top++] = node.right;
      stack[top++] = node.left;
    } else {
      stack[top++] = node.left;
      stack[top++] = node.right;
    }
  }
  if (best.triangle >= 0) best.distance_m = std::sqrt(best_d2);
  return best;
}

std::optional<double> TriangleBvh::FirstHit(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                            double min_s, int skip_triangle) const {
  if (nodes_.empty()) return std::nullopt;
  const Eigen::Vector3d d = b - a;
  std::optional<double> best;
  double best_s = 1.0;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!SegmentOverlapsBox(a, d, 0.0, best_s, node.box)) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const int t = order_[i];
        if (t == skip_triangle) continue;
        const std::optional<double> s =
            IntersectSegmentTriangle(a, b, Corner(t, 0), Corner(t, 1), Corner(t, 2));
        if (s && *s > min_s && (!best || *s < best_s)) {
          best = s;
          best_s = *s;
        }
      }
      continue;
    }
    stack[top++] = node.right;
    stack[top++] = node.left;
  }
  return best;
}

}  // namespace democap::geometry::internal
