// Triangle meshes of parts: loading (assimp), validation, topology, primitive
// generators and a stable content hash.
//
// A TriangleMesh is a plain value in the part's own frame, in metres. Nothing
// here keeps state; every function is safe to call from any thread on
// distinct or const arguments.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "server/common/status.h"

namespace democap::geometry {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices_m;  // part frame, metres
  // Indices into vertices_m; counter-clockwise seen from outside (outward
  // right-hand normal) for a correctly wound closed mesh.
  std::vector<Eigen::Vector3i> triangles;

  bool operator==(const TriangleMesh&) const = default;
};

// Reads every mesh of the scene in `path` (any format assimp reads: OBJ, STL,
// PLY, glTF/GLB, ...), applies the node transforms, multiplies coordinates by
// `scale_to_m` (e.g. 0.001 for a file in millimetres) and merges the result
// into one mesh. Polygons are triangulated; points and lines are dropped;
// vertices at bit-identical positions are welded (formats such as STL repeat
// them per facet) and triangles that collapse under welding are dropped. A node
// transform that mirrors (negative determinant) flips winding so that outward
// stays outward.
//
// On failure the message names the file and the cause:
//   NotFound         the file does not exist;
//   IoError          it is not a regular file;
//   InvalidArgument  empty file, unreadable (assimp's message), no meshes, no
//                    triangles, degenerate (see ValidateMesh), bad scale.
// Each call uses its own Assimp::Importer, so concurrent calls are safe.
Result<TriangleMesh> LoadMesh(const std::string& path, double scale_to_m);

// OK when the mesh has at least one triangle, every index is in range, every
// coordinate is finite and the surface has non-zero area (which also rules
// out all vertices collinear). `name` prefixes the message, e.g. a file name.
Status ValidateMesh(const TriangleMesh& mesh, const std::string& name);

double SurfaceArea(const TriangleMesh& mesh);

// Signed volume by the divergence theorem: positive for a closed, outward-wound
// mesh, negative for an inward-wound one; meaningless for an open mesh.
double SignedVolume(const TriangleMesh& mesh);

// Edge structure. A mesh is closed (watertight and consistently oriented) when
// every directed edge a→b occurs exactly once and its reverse b→a exactly once.
struct MeshTopology {
  int edges = 0;               // undirected edges
  int boundary_edges = 0;      // used by one triangle
  int inconsistent_edges = 0;  // used by two triangles with the same direction
  int non_manifold_edges = 0;  // used by more than two triangles
  bool closed() const {
    return boundary_edges == 0 && inconsistent_edges == 0 && non_manifold_edges == 0;
  }
  // e.g. "closed" or "open: 4 boundary edges, 1 non-manifold edge".
  std::string Describe() const;
};
MeshTopology AnalyzeTopology(const TriangleMesh& mesh);

// Applies `T` to every vertex; flips winding when `T` mirrors.
TriangleMesh TransformMesh(const TriangleMesh& mesh, const Eigen::Affine3d& T);

// Primitive parts, closed and outward-wound, centred on the origin. Used by
// tests, benchmarks and generated catalog parts. Segment counts below 3 are
// raised to 3; non-positive sizes give a mesh that ValidateMesh rejects.
TriangleMesh MakeBox(const Eigen::Vector3d& half_extents_m);  // 8 vertices, 12 triangles
// Axis z, from -half_height_m to +half_height_m; 4·segments triangles.
TriangleMesh MakeCylinder(double radius_m, double half_height_m, int segments);
// Subdivided icosahedron with vertices on the sphere; 20·4^subdivisions triangles.
TriangleMesh MakeIcosphere(double radius_m, int subdivisions);
// Torus around z, tube centre at major_radius_m; 2·major_segments·minor_segments
// triangles (100 × 50 gives 10,000).
TriangleMesh MakeTorus(double major_radius_m, double minor_radius_m, int major_segments,
                       int minor_segments);

// 16 lowercase hex digits: FNV-1a 64 over the vertex count, the IEEE-754 bits
// of every coordinate (-0 counted as +0), the triangle count and every index,
// all serialised little-endian, so the value is the same on every platform
// and changes whenever geometry or connectivity does. Keys the collider cache.
std::string MeshHash(const TriangleMesh& mesh);

}  // namespace democap::geometry
