#include "server/geometry/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <numeric>
#include <sstream>
#include <utility>

#include "server/geometry/hash_internal.h"

namespace democap::geometry {
namespace {

// Relative to the squared bounding-box diagonal: a surface smaller than this
// is rounding noise, not area (double epsilon is 2.2e-16).
constexpr double kMinRelativeArea = 1e-14;
// Relative to the bounding-box diagonal, for "all vertices on one line".
constexpr double kCollinearTolerance = 1e-9;

double BoxDiagonal(const std::vector<Eigen::Vector3d>& v) {
  if (v.empty()) return 0.0;
  Eigen::AlignedBox3d box;
  for (const auto& p : v) box.extend(p);
  return box.diagonal().norm();
}

bool AllCollinear(const std::vector<Eigen::Vector3d>& v, double diagonal) {
  const Eigen::Vector3d& a = v[0];
  size_t far = 0;
  for (size_t i = 1; i < v.size(); ++i) {
    if ((v[i] - a).squaredNorm() > (v[far] - a).squaredNorm()) far = i;
  }
  const Eigen::Vector3d d = v[far] - a;
  if (d.norm() == 0.0) return true;
  const Eigen::Vector3d u = d.normalized();
  for (const auto& p : v) {
    if ((p - a).cross(u).norm() > kCollinearTolerance * diagonal) return false;
  }
  return true;
}

std::string Plural(int n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

// Welds bit-identical positions (after -0 == +0), drops triangles that repeat
// a vertex and vertices no triangle uses. Coordinates must be finite.
TriangleMesh WeldAndCompact(TriangleMesh in) {
  const int n = static_cast<int>(in.vertices_m.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](int a, int b) {
    const auto& p = in.vertices_m[a];
    const auto& q = in.vertices_m[b];
    for (int k = 0; k < 3; ++k) {
      if (p[k] < q[k]) return true;
      if (q[k] < p[k]) return false;
    }
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<int> representative(n);
  for (int k = 0; k < n; ++k) {
    const int i = order[k];
    const bool same_as_previous = k > 0 && in.vertices_m[order[k - 1]] == in.vertices_m[i];
    representative[i] = same_as_previous ? representative[order[k - 1]] : i;
  }

  TriangleMesh out;
  std::vector<char> used(n, 0);
  for (const auto& t : in.triangles) {
    const Eigen::Vector3i w(representative[t[0]], representative[t[1]], representative[t[2]]);
    if (w[0] == w[1] || w[1] == w[2] || w[2] == w[0]) continue;
    out.triangles.push_back(w);
    used[w[0]] = used[w[1]] = used[w[2]] = 1;
  }
  std::vector<int> new_index(n, -1);
  for (int i = 0; i < n; ++i) {
    if (used[i]) {
      new_index[i] = static_cast<int>(out.vertices_m.size());
      out.vertices_m.push_back(in.vertices_m[i]);
    }
  }
  for (auto& t : out.triangles)
    t = Eigen::Vector3i(new_index[t[0]], new_index[t[1]], new_index[t[2]]);
  return out;
}

struct SceneMerger {
  const aiScene* scene;
  double scale;
  TriangleMesh mesh;
  bool non_finite = false;

  void Node(const aiNode* node, const Eigen::Matrix4d& T_parent) {
    Eigen::Matrix4d local;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) local(r, c) = node->mTransformation[r][c];
    }
    const Eigen::Matrix4d T = T_parent * local;
    for (unsigned k = 0; k < node->mNumMeshes; ++k) {
      const unsigned index = node->mMeshes[k];
      if (index < scene->mNumMeshes) Mesh(scene->mMeshes[index], T);
    }
    for (unsigned k = 0; k < node->mNumChildren; ++k) Node(node->mChildren[k], T);
  }

  void Mesh(const aiMesh* m, const Eigen::Matrix4d& T) {
    const int offset = static_cast<int>(mesh.vertices_m.size());
    for (unsigned i = 0; i < m->mNumVertices; ++i) {
      const aiVector3D& v = m->mVertices[i];
      const Eigen::Vector4d p = T * Eigen::Vector4d(v.x, v.y, v.z, 1.0);
      const Eigen::Vector3d q = scale * p.head<3>();
      if (!q.allFinite()) non_finite = true;
      mesh.vertices_m.push_back(q);
    }
    const bool mirrored = T.topLeftCorner<3, 3>().determinant() < 0.0;
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      const int a = offset + static_cast<int>(face.mIndices[0]);
      const int b = offset + static_cast<int>(face.mIndices[1]);
      const int c = offset + static_cast<int>(face.mIndices[2]);
      mesh.triangles.emplace_back(a, mirrored ? c : b, mirrored ? b : c);
    }
  }
};

}  // namespace

Status ValidateMesh(const TriangleMesh& mesh, const std::string& name) {
  if (mesh.triangles.empty()) return InvalidArgument(name + ": no triangles");
  const int n = static_cast<int>(mesh.vertices_m.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.triangles[t][k];
      if (i < 0 || i >= n) {
        return InvalidArgument(name + ": triangle " + std::to_string(t) + " references vertex " +
                               std::to_string(i) + " of " + std::to_string(n));
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if (!mesh.vertices_m[i].allFinite()) {
      return InvalidArgument(name + ": degenerate: non-finite coordinate in vertex " +
                             std::to_string(i));
    }
  }
  const double diagonal = BoxDiagonal(mesh.vertices_m);
  if (diagonal == 0.0) return InvalidArgument(name + ": degenerate: all vertices coincide");
  if (SurfaceArea(mesh) <= kMinRelativeArea * diagonal * diagonal) {
    if (AllCollinear(mesh.vertices_m, diagonal)) {
      return InvalidArgument(name + ": degenerate: all vertices collinear");
    }
    return InvalidArgument(name + ": degenerate: zero surface area");
  }
  return Status::Ok();
}

Result<TriangleMesh> LoadMesh(const std::string& path, double scale_to_m) {
  namespace fs = std::filesystem;
  const std::string name = "mesh \"" + path + "\"";
  if (!std::isfinite(scale_to_m) || scale_to_m <= 0.0) {
    std::ostringstream s;
    s << name << ": scale_to_m must be finite and positive, got " << scale_to_m;
    return InvalidArgument(s.str());
  }
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return NotFound(name + ": file not found");
  if (!fs::is_regular_file(status)) return IoError(name + ": not a regular file");
  const auto size = fs::file_size(path, ec);
  if (ec) return IoError(name + ": " + ec.message());
  if (size == 0) return InvalidArgument(name + ": empty file");

  Assimp::Importer importer;
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (scene == nullptr) {
    return InvalidArgument(name + ": unreadable: " + importer.GetErrorString());
  }
  if (scene->mNumMeshes == 0) return InvalidArgument(name + ": no meshes");
  if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) {
    return InvalidArgument(name + ": unreadable: assimp reports an incomplete scene");
  }

  SceneMerger merger{scene, scale_to_m, {}, false};
  if (scene->mRootNode != nullptr) {
    merger.Node(scene->mRootNode, Eigen::Matrix4d::Identity());
  } else {
    for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
      merger.Mesh(scene->mMeshes[k], Eigen::Matrix4d::Identity());
    }
  }
  if (merger.non_finite) return InvalidArgument(name + ": degenerate: non-finite coordinate");
  if (merger.mesh.triangles.empty()) {
    return InvalidArgument(name + ": no triangles (only points or lines)");
  }
  TriangleMesh mesh = WeldAndCompact(std::move(merger.mesh));
  if (mesh.triangles.empty()) {
    return InvalidArgument(name + ": degenerate: every triangle repeats a vertex");
  }
  DEMOCAP_RETURN_IF_ERROR(ValidateMesh(mesh, name));
  return mesh;
}

double SurfaceArea(const TriangleMesh& mesh) {
  double area = 0.0;
  for (const auto& t : mesh.triangles) {
    const auto& a = mesh.vertices_m[t[0]];
    area += 0.5 * (mesh.vertices_m[t[1]] - a).cross(mesh.vertices_m[t[2]] - a).norm();
  }
  return area;
}

double SignedVolume(const TriangleMesh& mesh) {
  if (mesh.vertices_m.empty()) return 0.0;
  // About the first vertex rather than the origin: far fewer cancelling digits
  // for a part modelled away from its file's origin.
  const Eigen::Vector3d o = mesh.vertices_m[0];
  double six_volume = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_m[t[0]] - o;
    const Eigen::Vector3d b = mesh.vertices_m[t[1]] - o;
    const Eigen::Vector3d c = mesh.vertices_m[t[2]] - o;
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

std::string MeshTopology::Describe() const {
  if (closed()) return "closed";
  std::vector<std::string> parts;
  if (boundary_edges > 0) parts.push_back(Plural(boundary_edges, "boundary edge"));
  if (inconsistent_edges > 0) {
    parts.push_back(Plural(inconsistent_edges, "edge") + " with inconsistent winding");
  }
  if (non_manifold_edges > 0) parts.push_back(Plural(non_manifold_edges, "non-manifold edge"));
  std::string s = "open:";
  for (size_t i = 0; i < parts.size(); ++i) {
    s.append(i == 0 ? " " : ", ");
    s.append(parts[i]);
  }
  return s;
}

MeshTopology AnalyzeTopology(const TriangleMesh& mesh) {
  // One key per triangle edge: low vertex, high vertex, direction bit;
  // sorting groups the uses of each undirected edge.
  std::vector<uint64_t> edges;
  edges.reserve(3 * mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) continue;  // no area, no boundary
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<uint32_t>(t[k]);
      const auto b = static_cast<uint32_t>(t[(k + 1) % 3]);
      edges.push_back((uint64_t{std::min(a, b)} << 33) | (uint64_t{std::max(a, b)} << 1) |
                      (a < b ? 0 : 1));
    }
  }
  std::sort(edges.begin(), edges.end());
  MeshTopology topology;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    int forward = 0;
    int backward = 0;
    while (j < edges.size() && (edges[j] >> 1) == (edges[i] >> 1)) {
      (edges[j] & 1 ? backward : forward)++;
      ++j;
    }
    ++topology.edges;
    if (forward + backward == 1) {
      ++topology.boundary_edges;
    } else if (forward + backward == 2) {
      if (forward != 1) ++topology.inconsistent_edges;
    } else {
      ++topology.non_manifold_edges;
    }
    i = j;
  }
  return topology;
}

TriangleMesh TransformMesh(const TriangleMesh& mesh, const Eigen::Affine3d& T) {
  TriangleMesh out;
  out.vertices_m.reserve(mesh.vertices_m.size());
  for (const auto& v : mesh.vertices_m) out.vertices_m.push_back(T * v);
  const bool mirrored = T.linear().determinant() < 0.0;
  out.triangles = mesh.triangles;
  if (mirrored) {
    for (auto& t : out.triangles) std::swap(t[1], t[2]);
  }
  return out;
}

TriangleMesh MakeBox(const Eigen::Vector3d& h) {
  TriangleMesh m;
  // Vertex i has +x if bit 0 is set, +y for bit 1, +z for bit 2.
  for (int i = 0; i < 8; ++i) {
    m.vertices_m.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(),
                              i & 4 ? h.z() : -h.z());
  }
  m.triangles = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}, {0, 1, 5}, {0, 5, 4},
                 {2, 6, 7}, {2, 7, 3}, {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};
  return m;
}

TriangleMesh MakeCylinder(double radius_m, double half_height_m, int segments) {
  const int n = std::max(3, segments);
  TriangleMesh m;
  for (int z = 0; z < 2; ++z) {
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * std::numbers::pi * i / n;
      m.vertices_m.emplace_back(radius_m * std::cos(a), radius_m * std::sin(a),
                                z ? half_height_m : -half_height_m);
    }
  }
  const int bottom_centre = 2 * n;
  const int top_centre = 2 * n + 1;
  m.vertices_m.emplace_back(0.0, 0.0, -half_height_m);
  m.vertices_m.emplace_back(0.0, 0.0, half_height_m);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.triangles.emplace_back(i, j, n + j);
    m.triangles.emplace_back(i, n + j, n + i);
    m.triangles.emplace_back(bottom_centre, j, i);
    m.triangles.emplace_back(top_centre, n + i, n + j);
  }
  return m;
}

TriangleMesh MakeIcosphere(double radius_m, int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh m;
  m.vertices_m = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                  {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : m.vertices_m) v.normalize();
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto [it, inserted] = midpoints.try_emplace(key, static_cast<int>(m.vertices_m.size()));
      if (inserted) m.vertices_m.push_back((m.vertices_m[a] + m.vertices_m[b]).normalized());
      return it->second;
    };
    std::vector<Eigen::Vector3i> finer;
    finer.reserve(4 * m.triangles.size());
    for (const auto& f : m.triangles) {
      const int ab = midpoint(f[0], f[1]);
      const int bc = midpoint(f[1], f[2]);
      const int ca = midpoint(f[2], f[0]);
      finer.emplace_back(f[0], ab, ca);
      finer.emplace_back(f[1], bc, ab);
      finer.emplace_back(f[2], ca, bc);
      finer.emplace_back(ab, bc, ca);
    }
    m.triangles = std::move(finer);
  }
  for (auto& v : m.vertices_m) v *= radius_m;
  return m;
}

TriangleMesh MakeTorus(double major_radius_m, double minor_radius_m, int major_segments,
                       int minor_segments) {
  const int nu = std::max(3, major_segments);
  const int nv = std::max(3, minor_segments);
  TriangleMesh m;
  for (int i = 0; i < nu; ++i) {
    const double u = 2.0 * std::numbers::pi * i / nu;
    for (int j = 0; j < nv; ++j) {
      const double v = 2.0 * std::numbers::pi * j / nv;
      const double ring = major_radius_m + minor_radius_m * std::cos(v);
      m.vertices_m.emplace_back(ring * std::cos(u), ring * std::sin(u),
                                minor_radius_m * std::sin(v));
    }
  }
  auto index = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.triangles.emplace_back(index(i, j), index(i + 1, j), index(i + 1, j + 1));
      m.triangles.emplace_back(index(i, j), index(i + 1, j + 1), index(i, j + 1));
    }
  }
  return m;
}

std::string MeshHash(const TriangleMesh& mesh) {
  internal::Fnv1a64 h;
  h.U64(mesh.vertices_m.size());
  for (const auto& v : mesh.vertices_m) {
    for (int k = 0; k < 3; ++k) h.Double(v[k]);
  }
  h.U64(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) h.U32(static_cast<uint32_t>(t[k]));
  }
  return internal::Hex64(h.value());
}

}  // namespace democap::geometry
