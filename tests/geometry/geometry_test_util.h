// Test-only helpers for tests/physics: brute-force geometry (independent of the
// library's BVH, so tests check it rather than repeat it), mesh file writers
// for the formats LoadMesh must read, and scratch directories.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "server/geometry/mesh.h"

namespace democap::geometry::testing {

// Nearest point of triangle abc to p by projecting onto the plane and, when
// the projection falls outside, onto the three edges (a different method from
// the library's Voronoi-region walk).
inline Eigen::Vector3d ClosestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return a + t * ab;
}

inline double DistanceToTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  if (n.squaredNorm() > 0.0) {
    const Eigen::Vector3d q = p - n.dot(p - a) / n.squaredNorm() * n;
    const bool inside = (b - a).cross(q - a).dot(n) >= 0.0 && (c - b).cross(q - b).dot(n) >= 0.0 &&
                        (a - c).cross(q - c).dot(n) >= 0.0;
    if (inside) return (p - q).norm();
  }
  return std::min({(p - ClosestOnSegment(p, a, b)).norm(), (p - ClosestOnSegment(p, b, c)).norm(),
                   (p - ClosestOnSegment(p, c, a)).norm()});
}

// Unsigned distance from p to the surface, every triangle visited.
inline double DistanceToMesh(const Eigen::Vector3d& p, const TriangleMesh& m) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : m.triangles) {
    best = std::min(
        best, DistanceToTriangle(p, m.vertices_m[t[0]], m.vertices_m[t[1]], m.vertices_m[t[2]]));
  }
  return best;
}

// Generalised winding number (Jacobson et al. 2013) by the solid angle of
// each triangle (Van Oosterom & Strackee 1983): 1 inside a closed outward
// mesh, 0 outside, -1 inside an inward one.
inline double WindingNumber(const Eigen::Vector3d& p, const TriangleMesh& m) {
  double total = 0.0;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices_m[t[0]] - p;
    const Eigen::Vector3d b = m.vertices_m[t[1]] - p;
    const Eigen::Vector3d c = m.vertices_m[t[2]] - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(num, den);
  }
  return total / (4.0 * std::numbers::pi);
}

// Triangles as position triples, each rotated to start at its smallest corner
// (winding kept), sorted: equal for meshes with the same oriented geometry
// whatever their vertex order.
using Corner = std::array<double, 3>;
using Face = std::array<Corner, 3>;
inline std::vector<Face> CanonicalFaces(const TriangleMesh& m) {
  std::vector<Face> faces;
  for (const auto& t : m.triangles) {
    Face f;
    for (int k = 0; k < 3; ++k) {
      const auto& v = m.vertices_m[t[k]];
      f[k] = {v.x(), v.y(), v.z()};
    }
    const int first = static_cast<int>(std::min_element(f.begin(), f.end()) - f.begin());
    std::rotate(f.begin(), f.begin() + first, f.end());
    faces.push_back(f);
  }
  std::sort(faces.begin(), faces.end());
  return faces;
}

// A fresh empty directory per test, under gtest's temporary directory.
inline std::filesystem::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "democap_geometry" /
                              (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

// ---- Writers: coordinates in file units, multiplied by `to_file`. ----

inline std::string ToObj(const TriangleMesh& m, double to_file) {
  std::ostringstream s;
  s.precision(17);
  s << "# democap test mesh\n";
  for (const auto& v : m.vertices_m) {
    s << "v " << v.x() * to_file << " " << v.y() * to_file << " " << v.z() * to_file << "\n";
  }
  for (const auto& t : m.triangles)
    s << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  return s.str();
}

inline std::string ToAsciiPly(const TriangleMesh& m, double to_file) {
  std::ostringstream s;
  s.precision(17);
  s << "ply\nformat ascii 1.0\nelement vertex " << m.vertices_m.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.triangles.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : m.vertices_m) {
    s << v.x() * to_file << " " << v.y() * to_file << " " << v.z() * to_file << "\n";
  }
  for (const auto& t : m.triangles) s << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return s.str();
}

template <typename T>
void AppendRaw(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // test hosts are little-endian, like STL and glTF
  out->append(bytes, sizeof(T));
}

inline std::string ToBinaryStl(const TriangleMesh& m, double to_file) {
  std::string s(80, '\0');  // header; must not start with "solid"
  s.replace(0, 12, "democap test");
  AppendRaw<uint32_t>(&s, static_cast<uint32_t>(m.triangles.size()));
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d n = (m.vertices_m[t[1]] - m.vertices_m[t[0]])
                                  .cross(m.vertices_m[t[2]] - m.vertices_m[t[0]])
                                  .normalized();
    for (int k = 0; k < 3; ++k) AppendRaw<float>(&s, static_cast<float>(n[k]));
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) {
        AppendRaw<float>(&s, static_cast<float>(m.vertices_m[t[c]][k] * to_file));
      }
    }
    AppendRaw<uint16_t>(&s, 0);
  }
  return s;
}

inline std::string Base64(const std::string& in) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(kAlphabet[(v >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    out += {kAlphabet[(v >> 18) & 63], kAlphabet[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += {kAlphabet[(v >> 18) & 63], kAlphabet[(v >> 12) & 63], kAlphabet[(v >> 6) & 63], '='};
  }
  return out;
}

// glTF 2.0, one mesh with an embedded (data URI) buffer, instanced by one
// node per entry of `node_json` (e.g. R"("translation": [1, 0, 0])").
inline std::string ToGltf(const TriangleMesh& m, double to_file,
                          const std::vector<std::string>& node_json = {""}) {
  std::string buffer;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& v : m.vertices_m) {
    for (int k = 0; k < 3; ++k) AppendRaw<float>(&buffer, static_cast<float>(v[k] * to_file));
    lo = lo.cwiseMin(v * to_file);
    hi = hi.cwiseMax(v * to_file);
  }
  const size_t positions = buffer.size();
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) AppendRaw<uint32_t>(&buffer, static_cast<uint32_t>(t[k]));
  }
  std::ostringstream s;
  s.precision(9);
  s << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [)";
  for (size_t i = 0; i < node_json.size(); ++i) s << (i ? ", " : "") << i;
  s << R"(]}], "nodes": [)";
  for (size_t i = 0; i < node_json.size(); ++i) {
    s << (i ? ", " : "") << R"({"mesh": 0)" << (node_json[i].empty() ? "" : ", ") << node_json[i]
      << "}";
  }
  s << R"(], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],)"
    << R"( "buffers": [{"byteLength": )" << buffer.size()
    << R"(, "uri": "data:application/octet-stream;base64,)" << Base64(buffer) << R"("}],)"
    << R"( "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": )" << positions
    << R"(, "target": 34962}, {"buffer": 0, "byteOffset": )" << positions << R"(, "byteLength": )"
    << buffer.size() - positions << R"(, "target": 34963}],)"
    << R"( "accessors": [{"bufferView": 0, "componentType": 5126, "count": )" << m.vertices_m.size()
    << R"(, "type": "VEC3", "min": [)" << lo.x() << ", " << lo.y() << ", " << lo.z()
    << "], \"max\": [" << hi.x() << ", " << hi.y() << ", " << hi.z() << "]}, "
    << R"({"bufferView": 1, "componentType": 5125, "count": )" << 3 * m.triangles.size()
    << R"(, "type": "SCALAR"}]})";
  return s.str();
}

}  // namespace democap::geometry::testing
