#include "server/analysis/contact_points.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace democap::analysis {

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double den = d1 - d3;
    return den > 0 ? Eigen::Vector3d(a + (d1 / den) * ab) : a;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double den = d2 - d6;
    return den > 0 ? Eigen::Vector3d(a + (d2 / den) * ac) : a;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double den = (d4 - d3) + (d5 - d6);
    return den > 0 ? Eigen::Vector3d(b + ((d4 - d3) / den) * (c - b)) : b;
  }
  const double den = va + vb + vc;
  if (!(den > 0)) {
    // Degenerate (collinear) triangle: the nearest of its three edges.
    Eigen::Vector3d best = a;
    for (const auto& [u, v] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      const Eigen::Vector3d e = v - u;
      const double l2 = e.squaredNorm();
      const double t = l2 > 0 ? std::clamp((p - u).dot(e) / l2, 0.0, 1.0) : 0.0;
      const Eigen::Vector3d q = u + t * e;
      if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
    }
    return best;
  }
  const double v = vb / den, w = vc / den;
  return a + v * ab + w * ac;
}

Result<MeshContact> NearestMeshContact(const PartMesh& mesh, const std::vector<Capsule>& capsules) {
  if (mesh.indices.empty() || mesh.indices.size() % 3 != 0) {
    return InvalidArgument("contact: mesh has " + std::to_string(mesh.indices.size()) +
                           " indices, not a positive multiple of 3");
  }
  for (uint32_t i : mesh.indices) {
    if (i >= mesh.vertices_m.size()) {
      return InvalidArgument("contact: mesh index " + std::to_string(i) + " beyond its " +
                             std::to_string(mesh.vertices_m.size()) + " vertices");
    }
  }
  if (capsules.empty()) return InvalidArgument("contact: no finger capsules");
  MeshContact best;
  best.gap_m = std::numeric_limits<double>::infinity();
  constexpr double kInvPhi = 0.6180339887498949;
  for (const Capsule& cap : capsules) {
    const Eigen::Vector3d axis = cap.b - cap.a;
    for (size_t k = 0; k < mesh.indices.size(); k += 3) {
      const Eigen::Vector3d& a = mesh.vertices_m[mesh.indices[k]];
      const Eigen::Vector3d& b = mesh.vertices_m[mesh.indices[k + 1]];
      const Eigen::Vector3d& c = mesh.vertices_m[mesh.indices[k + 2]];
      auto dist = [&](double t, Eigen::Vector3d* q) {
        const Eigen::Vector3d p = cap.a + t * axis;
        *q = ClosestPointOnTriangle(p, a, b, c);
        return (*q - p).norm();
      };
      double lo = 0, hi = 1;
      Eigen::Vector3d q;
      if (axis.squaredNorm() > 0) {
        double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
        double f1 = dist(x1, &q), f2 = dist(x2, &q);
        while (hi - lo > 1e-7) {
          if (f1 <= f2) {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - kInvPhi * (hi - lo);
            f1 = dist(x1, &q);
          } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + kInvPhi * (hi - lo);
            f2 = dist(x2, &q);
          }
        }
      }
      // The ends too: golden section converges inside [0, 1] only to 1e-7 of them.
      for (double t : {0.5 * (lo + hi), 0.0, 1.0}) {
        const double g = dist(t, &q) - cap.radius_m;
        if (g < best.gap_m) {
          best.gap_m = g;
          best.point_m = q;
        }
      }
    }
  }
  return best;
}

}  // namespace democap::analysis
