// Closed, outward-wound solids for the demo catalog's part meshes: extruded
// plates with stepped holes, solids of revolution and stacks of
// rectangles, in millimetres.
//
// Every vertex is rounded to 0.1 µm (4 decimals), the precision the OBJ files
// are written with, and vertices are welded here on that grid, so a file
// reloads to exactly the positions and connectivity built here and
// geometry::LoadMesh's welding of bit-identical positions changes nothing.
// Separate shells of one part (e.g. the tail fin on the body upper) must
// therefore not share a vertex position; they may touch along faces.
//
// A generator bug (a face that does not close, a triangle that collapses) is
// a broken invariant: it aborts with the values, it is not a Status.
// Single-threaded values; no global state.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "server/geometry/mesh.h"

namespace democap::catalog {

// A point of a planform: x and z of the part frame (y is up), millimetres.
struct PlanPoint {
  double x = 0.0;
  double z = 0.0;
};

// Segments of every round feature (holes, bolts). Polygons circumscribe the
// nominal circle (their flats are at the nominal radius), so a shank of
// radius r fits a hole of radius r face to face instead of overlapping it.
inline constexpr int kRoundSegments = 16;

class SolidBuilder {
 public:
  // Index of the vertex at p (rounded to 4 decimals), welded with any earlier
  // vertex at the same rounded position.
  int Vertex(const Eigen::Vector3d& p_mm);
  // Adds triangle abc wound so that its normal points along `outward` (which
  // need only be on the outward side of the face, not exact). Aborts when the
  // triangle is degenerate or nearly perpendicular to `outward`.
  void Triangle(int a, int b, int c, const Eigen::Vector3d& outward);
  // Planar convex quad abcd (in order around its boundary) as two triangles.
  void Quad(int a, int b, int c, int d, const Eigen::Vector3d& outward);

  const geometry::TriangleMesh& mesh_mm() const { return mesh_; }
  // The mesh, checked closed (geometry::AnalyzeTopology) with positive volume;
  // aborts naming `what` otherwise.
  geometry::TriangleMesh Finish(const char* what) const;

 private:
  geometry::TriangleMesh mesh_;  // millimetres
  std::map<std::array<int64_t, 3>, int> index_;
};

// A hole drilled from the top face: radius (of the circumscribed polygon's
// flats) and depth below the top face where that radius ends, widest first
// (e.g. a counterbore then the clearance hole). A through hole's last step
// ends at the bottom face; a blind hole ends in a flat floor.
struct Hole {
  PlanPoint centre;
  std::vector<std::pair<double, double>> radius_depth_mm;
  bool through = false;
};

// A convex piece of a planform, with at most one hole strictly inside it.
// Cells of one plate tile its planform; neighbours share whole edges (same
// two corners). Corners may be given in either winding.
struct PlateCell {
  std::vector<PlanPoint> corners;
  std::optional<Hole> hole;
};

// The planform extruded from y_bottom to y_top, holes cut. Top and bottom
// faces are triangulated per cell between the hole's polygon and the cell's
// boundary, so that several holes need several cells.
void AddPlate(SolidBuilder* builder, const std::vector<PlateCell>& cells, double y_bottom_mm,
              double y_top_mm);

// A solid of revolution about the y axis. `profile` runs from a point on the
// axis (r = 0) at the bottom, along the outside, to a point on the axis at the
// top; every point between has r > 0. Radii are the flats of a `segments`-gon
// whose first vertex is at angle `phase_rad` from +x towards +z.
void AddLathe(SolidBuilder* builder, const std::vector<std::pair<double, double>>& profile_r_y_mm,
              int segments, double phase_rad);

// An axis-aligned rectangle {x_min, x_max, z_min, z_max} at height y.
struct RectLevel {
  std::array<double, 4> rect;
  double y = 0.0;
};

// The solid through rectangles at strictly increasing heights: each pair of
// neighbouring levels bounds a band of planar faces, capped at both ends (two
// equal levels: a box; two different: a tapered block). Give a tapered side a
// short vertical band where it meets a cap: the point collider cannot keep
// its spheres inside an acute convex edge (docs/catalog.md).
void AddRectStack(SolidBuilder* builder, const std::vector<RectLevel>& levels);

}  // namespace democap::catalog
