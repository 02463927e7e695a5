#include "server/catalog/tools/solids.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>

namespace democap::catalog {
namespace {

constexpr double kGrid = 1e4;  // vertices on a 0.1 µm grid: the OBJ's 4 decimals
// Ray hits closer than this to a kept boundary point are dropped: no slivers.
constexpr double kMinBoundarySpacingMm = 0.5;
// A boundary point within this of an edge lies on it (points are rounded to
// the grid, so slanted edges are met to about 1e-4 mm).
constexpr double kOnEdgeMm = 1e-3;

[[noreturn]] void Fail(const char* what, double a = 0.0, double b = 0.0) {
  std::fprintf(stderr, "democap-make-catalog: solid generator bug: %s (%.9g, %.9g)\n", what, a, b);
  std::abort();
}

double Round(double v) {
  const double r = std::round(v * kGrid) / kGrid;
  return r == 0.0 ? 0.0 : r;  // no -0
}

PlanPoint RoundPoint(PlanPoint p) { return {Round(p.x), Round(p.z)}; }

double Cross(PlanPoint o, PlanPoint a, PlanPoint b) {
  return (a.x - o.x) * (b.z - o.z) - (a.z - o.z) * (b.x - o.x);
}

// Angle of p seen from c, in [0, 2π).
double AngleFrom(PlanPoint c, PlanPoint p) {
  double a = std::atan2(p.z - c.z, p.x - c.x);
  if (a < 0) a += 2.0 * std::numbers::pi;
  return a;
}

double DistanceToSegment(PlanPoint p, PlanPoint a, PlanPoint b) {
  const double dx = b.x - a.x, dz = b.z - a.z;
  const double t =
      std::clamp(((p.x - a.x) * dx + (p.z - a.z) * dz) / (dx * dx + dz * dz), 0.0, 1.0);
  return std::hypot(p.x - (a.x + t * dx), p.z - (a.z + t * dz));
}

bool Same(PlanPoint a, PlanPoint b) { return a.x == b.x && a.z == b.z; }

double PolygonArea(const std::vector<PlanPoint>& p) {
  double twice = 0.0;
  for (size_t i = 0; i < p.size(); ++i) twice += Cross({0, 0}, p[i], p[(i + 1) % p.size()]);
  return std::abs(twice) / 2.0;
}

// Circumradius of the regular `segments`-gon whose flats are at r.
double Circumradius(double r, int segments) { return r / std::cos(std::numbers::pi / segments); }

struct Cell {
  std::vector<PlanPoint> corners;  // sorted by angle around pivot
  PlanPoint pivot;                 // hole centre, or the corners' mean
  std::optional<Hole> hole;
  std::vector<PlanPoint> chain;  // every boundary point, by angle around pivot
};

Eigen::Vector3d At(PlanPoint p, double y) { return {p.x, y, p.z}; }

Eigen::Vector3d Horizontal(PlanPoint from, PlanPoint to) {
  return {to.x - from.x, 0.0, to.z - from.z};
}

// A ring of the hole polygon around c at height y: indices by angle.
std::vector<int> Ring(SolidBuilder* b, PlanPoint c, double r, double y) {
  std::vector<int> ring;
  const double R = Circumradius(r, kRoundSegments);
  for (int k = 0; k < kRoundSegments; ++k) {
    const double a = 2.0 * std::numbers::pi * k / kRoundSegments;
    ring.push_back(b->Vertex({c.x + R * std::cos(a), y, c.z + R * std::sin(a)}));
  }
  return ring;
}

// Triangulates the annulus between a hole ring (angles 2πk/n around c) and
// the cell's boundary chain at height y by walking both in angle order.
// Returns the area covered.
double Zipper(SolidBuilder* b, const std::vector<int>& inner, const std::vector<PlanPoint>& chain,
              PlanPoint c, double y, const Eigen::Vector3d& outward) {
  const int n = static_cast<int>(inner.size());
  const int m = static_cast<int>(chain.size());
  std::vector<int> outer;
  std::vector<double> theta;
  for (const auto& p : chain) {
    outer.push_back(b->Vertex(At(p, y)));
    theta.push_back(AngleFrom(c, p));
  }
  const auto& v = b->mesh_mm().vertices_m;
  double area = 0.0;
  auto tri = [&](int p, int q, int r) {
    b->Triangle(p, q, r, outward);
    area += 0.5 * (v[q] - v[p]).cross(v[r] - v[p]).norm();
  };
  int i = 0, j = 0;
  while (i < n || j < m) {
    const double next_inner =
        i < n ? 2.0 * std::numbers::pi * (i + 1) / n : std::numeric_limits<double>::infinity();
    const double next_outer = j < m ? (j + 1 < m ? theta[j + 1] : theta[0] + 2.0 * std::numbers::pi)
                                    : std::numeric_limits<double>::infinity();
    if (next_inner <= next_outer) {
      tri(inner[i % n], inner[(i + 1) % n], outer[j % m]);
      ++i;
    } else {
      tri(inner[i % n], outer[(j + 1) % m], outer[j % m]);
      ++j;
    }
  }
  return area;
}

// Fan from the pivot over the chain at height y; returns the area covered.
double Fan(SolidBuilder* b, PlanPoint c, const std::vector<PlanPoint>& chain, double y,
           const Eigen::Vector3d& outward) {
  const int centre = b->Vertex(At(c, y));
  const auto& v = b->mesh_mm().vertices_m;
  double area = 0.0;
  for (size_t j = 0; j < chain.size(); ++j) {
    const int p = b->Vertex(At(chain[j], y));
    const int q = b->Vertex(At(chain[(j + 1) % chain.size()], y));
    b->Triangle(centre, p, q, outward);
    area += 0.5 * (v[p] - v[centre]).cross(v[q] - v[centre]).norm();
  }
  return area;
}

}  // namespace

int SolidBuilder::Vertex(const Eigen::Vector3d& p) {
  std::array<int64_t, 3> key;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(p[k])) Fail("non-finite vertex", p[k]);
    key[k] = std::llround(p[k] * kGrid);
  }
  auto [it, inserted] = index_.try_emplace(key, static_cast<int>(mesh_.vertices_m.size()));
  if (inserted) mesh_.vertices_m.emplace_back(Round(p.x()), Round(p.y()), Round(p.z()));
  return it->second;
}

void SolidBuilder::Triangle(int a, int b, int c, const Eigen::Vector3d& outward) {
  if (a == b || b == c || c == a) Fail("triangle repeats a vertex", a, b);
  const auto& v = mesh_.vertices_m;
  const Eigen::Vector3d n = (v[b] - v[a]).cross(v[c] - v[a]);
  if (n.norm() < 1e-9) Fail("degenerate triangle, area", n.norm());
  const double cosine = n.dot(outward) / (n.norm() * outward.norm());
  if (std::abs(cosine) < 0.05) Fail("triangle nearly perpendicular to its outward side", cosine);
  if (cosine > 0) {
    mesh_.triangles.emplace_back(a, b, c);
  } else {
    mesh_.triangles.emplace_back(a, c, b);
  }
}

void SolidBuilder::Quad(int a, int b, int c, int d, const Eigen::Vector3d& outward) {
  Triangle(a, b, c, outward);
  Triangle(a, c, d, outward);
}

geometry::TriangleMesh SolidBuilder::Finish(const char* what) const {
  const auto topology = geometry::AnalyzeTopology(mesh_);
  if (!topology.closed()) {
    std::fprintf(stderr, "democap-make-catalog: %s: %s\n", what, topology.Describe().c_str());
    Fail("mesh not closed");
  }
  if (!(geometry::SignedVolume(mesh_) > 0))
    Fail("mesh volume not positive", geometry::SignedVolume(mesh_));
  return mesh_;
}

void AddPlate(SolidBuilder* b, const std::vector<PlateCell>& input, double y_bottom, double y_top) {
  if (!(y_top > y_bottom)) Fail("plate thickness", y_bottom, y_top);
  std::vector<Cell> cells;
  for (const auto& in : input) {
    Cell cell;
    cell.hole = in.hole;
    PlanPoint mean;
    for (const auto& p : in.corners) {
      cell.corners.push_back(RoundPoint(p));
      mean.x += p.x / in.corners.size();
      mean.z += p.z / in.corners.size();
    }
    cell.pivot = in.hole ? RoundPoint(in.hole->centre) : RoundPoint(mean);
    std::sort(cell.corners.begin(), cell.corners.end(), [&](PlanPoint p, PlanPoint q) {
      return AngleFrom(cell.pivot, p) < AngleFrom(cell.pivot, q);
    });
    const size_t n = cell.corners.size();
    if (n < 3) Fail("cell with fewer than 3 corners", static_cast<double>(n));
    for (size_t i = 0; i < n; ++i) {
      // Convex, and the pivot strictly inside: every boundary point is seen
      // once, in angle order, from the pivot.
      if (Cross(cell.corners[i], cell.corners[(i + 1) % n], cell.corners[(i + 2) % n]) <= 0)
        Fail("cell not convex at corner", cell.corners[(i + 1) % n].x, cell.corners[(i + 1) % n].z);
      if (Cross(cell.pivot, cell.corners[i], cell.corners[(i + 1) % n]) <= 0)
        Fail("pivot not inside its cell", cell.pivot.x, cell.pivot.z);
    }
    cells.push_back(std::move(cell));
  }

  // Boundary points shared by all cells: corners, then where the holes'
  // polygon directions meet each cell's boundary (well-shaped triangles).
  std::vector<PlanPoint> points;
  auto add = [&](PlanPoint p, bool corner) {
    for (const auto& q : points) {
      if (Same(p, q)) return;
      if (!corner && std::hypot(p.x - q.x, p.z - q.z) < kMinBoundarySpacingMm) return;
    }
    points.push_back(p);
  };
  for (const auto& cell : cells)
    for (const auto& p : cell.corners) add(p, true);
  for (const auto& cell : cells) {
    if (!cell.hole) continue;
    const size_t n = cell.corners.size();
    for (int k = 0; k < kRoundSegments; ++k) {
      const double a = 2.0 * std::numbers::pi * k / kRoundSegments;
      const double dx = std::cos(a), dz = std::sin(a);
      double best = std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < n; ++i) {
        const PlanPoint p = cell.corners[i], q = cell.corners[(i + 1) % n];
        // pivot + t·d = p + s·(q − p)
        const double ex = q.x - p.x, ez = q.z - p.z;
        const double det = dx * (-ez) - dz * (-ex);
        if (std::abs(det) < 1e-12) continue;
        const double rx = p.x - cell.pivot.x, rz = p.z - cell.pivot.z;
        const double t = (rx * (-ez) - rz * (-ex)) / det;
        const double s = (dx * rz - dz * rx) / det;
        if (t > 0 && s >= -1e-12 && s <= 1 + 1e-12) best = std::min(best, t);
      }
      if (!std::isfinite(best)) Fail("hole direction meets no edge", a);
      add(RoundPoint({cell.pivot.x + best * dx, cell.pivot.z + best * dz}), false);
    }
  }
  auto on_edge = [&](PlanPoint p, PlanPoint a, PlanPoint q) {
    return DistanceToSegment(p, a, q) < kOnEdgeMm;
  };
  for (auto& cell : cells) {
    const size_t n = cell.corners.size();
    for (const auto& p : points) {
      for (size_t i = 0; i < n; ++i) {
        if (on_edge(p, cell.corners[i], cell.corners[(i + 1) % n])) {
          cell.chain.push_back(p);
          break;
        }
      }
    }
    std::sort(cell.chain.begin(), cell.chain.end(), [&](PlanPoint p, PlanPoint q) {
      return AngleFrom(cell.pivot, p) < AngleFrom(cell.pivot, q);
    });
  }
  // An edge is inside the planform when another cell has the same two corners.
  auto shared = [&](size_t self, PlanPoint a, PlanPoint q) {
    for (size_t c = 0; c < cells.size(); ++c) {
      if (c == self) continue;
      const auto& k = cells[c].corners;
      for (size_t i = 0; i < k.size(); ++i) {
        const PlanPoint u = k[i], w = k[(i + 1) % k.size()];
        if ((Same(u, a) && Same(w, q)) || (Same(u, q) && Same(w, a))) return true;
      }
    }
    return false;
  };

  const Eigen::Vector3d up(0, 1, 0);
  double top_area = 0.0, expected_area = 0.0;
  for (size_t c = 0; c < cells.size(); ++c) {
    const Cell& cell = cells[c];
    expected_area += PolygonArea(cell.corners);
    if (cell.hole) {
      const auto& steps = cell.hole->radius_depth_mm;
      if (steps.empty()) Fail("hole without steps");
      const PlanPoint h = cell.pivot;
      const double R0 = Circumradius(steps.front().first, kRoundSegments);
      expected_area -=
          0.5 * kRoundSegments * R0 * R0 * std::sin(2.0 * std::numbers::pi / kRoundSegments);
      top_area += Zipper(b, Ring(b, h, steps.front().first, y_top), cell.chain, h, y_top, up);
      double y = y_top;
      for (size_t s = 0; s < steps.size(); ++s) {
        const double r = steps[s].first;
        const double y_end = y_top - steps[s].second;
        const bool last = s + 1 == steps.size();
        if (last && cell.hole->through && std::abs(y_end - y_bottom) > 1e-9)
          Fail("through hole's last step does not reach the bottom", y_end, y_bottom);
        if (!(y_end < y) || !(y_end >= y_bottom)) Fail("hole step depth", y, y_end);
        const auto upper = Ring(b, h, r, y);
        const auto lower = Ring(b, h, r, y_end);
        for (int k = 0; k < kRoundSegments; ++k) {
          const int k1 = (k + 1) % kRoundSegments;
          const auto& v = b->mesh_mm().vertices_m;
          const Eigen::Vector3d mid = 0.5 * (v[upper[k]] + v[upper[k1]]);
          b->Quad(upper[k], upper[k1], lower[k1], lower[k], At(h, mid.y()) - mid);
        }
        if (!last) {
          const double r_next = steps[s + 1].first;
          if (r_next == r) Fail("hole step keeps its radius", r);
          const auto inner = Ring(b, h, r_next, y_end);
          for (int k = 0; k < kRoundSegments; ++k) {
            const int k1 = (k + 1) % kRoundSegments;
            b->Quad(lower[k], lower[k1], inner[k1], inner[k],
                    r_next < r ? up : Eigen::Vector3d(-up));
          }
        } else if (!cell.hole->through) {
          const int centre = b->Vertex(At(h, y_end));
          for (int k = 0; k < kRoundSegments; ++k)
            b->Triangle(centre, lower[k], lower[(k + 1) % kRoundSegments], up);
        }
        y = y_end;
      }
      if (cell.hole->through) {
        Zipper(b, Ring(b, h, steps.back().first, y_bottom), cell.chain, h, y_bottom, -up);
      } else {
        Fan(b, h, cell.chain, y_bottom, -up);
      }
    } else {
      top_area += Fan(b, cell.pivot, cell.chain, y_top, up);
      Fan(b, cell.pivot, cell.chain, y_bottom, -up);
    }
    // Walls along the planform's outline (not between cells).
    const size_t n = cell.corners.size();
    for (size_t j = 0; j < cell.chain.size(); ++j) {
      const PlanPoint p = cell.chain[j], q = cell.chain[(j + 1) % cell.chain.size()];
      bool outline = false;
      for (size_t i = 0; i < n; ++i) {
        const PlanPoint a = cell.corners[i], e = cell.corners[(i + 1) % n];
        if (on_edge(p, a, e) && on_edge(q, a, e)) {
          outline = !shared(c, a, e);
          break;
        }
      }
      if (!outline) continue;
      const PlanPoint mid{(p.x + q.x) / 2, (p.z + q.z) / 2};
      b->Quad(b->Vertex(At(p, y_bottom)), b->Vertex(At(q, y_bottom)), b->Vertex(At(q, y_top)),
              b->Vertex(At(p, y_top)), Horizontal(cell.pivot, mid));
    }
  }
  // A fold in a face would cover some of it twice (and every triangle faces
  // the right way, so nothing would cancel): the areas must agree, up to the
  // 0.1 µm rounding of the vertices.
  if (std::abs(top_area - expected_area) > 1e-2 + 1e-6 * expected_area)
    Fail("plate top face area", top_area, expected_area);
}

void AddLathe(SolidBuilder* b, const std::vector<std::pair<double, double>>& profile, int segments,
              double phase) {
  const size_t k_end = profile.size() - 1;
  if (profile.size() < 3 || profile.front().first != 0.0 || profile.back().first != 0.0)
    Fail("lathe profile must start and end on the axis");
  for (size_t k = 1; k < k_end; ++k)
    if (!(profile[k].first > 0)) Fail("lathe profile point on the axis", static_cast<double>(k));
  const double step = 2.0 * std::numbers::pi / segments;
  std::vector<std::vector<int>> rings(profile.size());
  for (size_t k = 0; k <= k_end; ++k) {
    const auto [r, y] = profile[k];
    if (r == 0.0) {
      rings[k] = {b->Vertex({0.0, y, 0.0})};
      continue;
    }
    const double R = Circumradius(r, segments);
    for (int i = 0; i < segments; ++i) {
      const double a = phase + step * i;
      rings[k].push_back(b->Vertex({R * std::cos(a), y, R * std::sin(a)}));
    }
  }
  for (size_t k = 0; k < k_end; ++k) {
    const double dr = profile[k + 1].first - profile[k].first;
    const double dy = profile[k + 1].second - profile[k].second;
    for (int i = 0; i < segments; ++i) {
      const int i1 = (i + 1) % segments;
      const double a = phase + step * (i + 0.5);
      const Eigen::Vector3d outward(dy * std::cos(a), -dr, dy * std::sin(a));
      const auto& lo = rings[k];
      const auto& hi = rings[k + 1];
      if (lo.size() == 1) {
        b->Triangle(lo[0], hi[i], hi[i1], outward);
      } else if (hi.size() == 1) {
        b->Triangle(lo[i], lo[i1], hi[0], outward);
      } else {
        b->Quad(lo[i], lo[i1], hi[i1], hi[i], outward);
      }
    }
  }
}

void AddRectStack(SolidBuilder* b, const std::vector<RectLevel>& levels) {
  if (levels.size() < 2)
    Fail("rectangle stack needs two levels", static_cast<double>(levels.size()));
  // ring[l]: the corners of level l, counter-clockwise in (x, z).
  std::vector<std::array<int, 4>> ring;
  std::vector<Eigen::Vector3d> centre;
  for (size_t l = 0; l < levels.size(); ++l) {
    const auto& [r, y] = levels[l];
    if (!(r[1] > r[0]) || !(r[3] > r[2])) Fail("stack rectangle", r[0], r[1]);
    if (l > 0 && !(y > levels[l - 1].y)) Fail("stack heights must increase", levels[l - 1].y, y);
    ring.push_back({b->Vertex({r[0], y, r[2]}), b->Vertex({r[1], y, r[2]}),
                    b->Vertex({r[1], y, r[3]}), b->Vertex({r[0], y, r[3]})});
    centre.emplace_back((r[0] + r[1]) / 2, y, (r[2] + r[3]) / 2);
  }
  const auto& pos = b->mesh_mm().vertices_m;
  const Eigen::Vector3d up(0, 1, 0);
  b->Quad(ring.front()[0], ring.front()[1], ring.front()[2], ring.front()[3], -up);
  b->Quad(ring.back()[0], ring.back()[1], ring.back()[2], ring.back()[3], up);
  for (size_t l = 0; l + 1 < levels.size(); ++l) {
    // Each band is a convex frustum: its faces point away from its middle.
    const Eigen::Vector3d middle = (centre[l] + centre[l + 1]) / 2;
    for (int k = 0; k < 4; ++k) {
      const int k1 = (k + 1) % 4;
      const Eigen::Vector3d face =
          (pos[ring[l][k]] + pos[ring[l][k1]] + pos[ring[l + 1][k1]] + pos[ring[l + 1][k]]) / 4;
      b->Quad(ring[l][k], ring[l][k1], ring[l + 1][k1], ring[l + 1][k], face - middle);
    }
  }
}

}  // namespace democap::catalog
