#include "server/geometry/mesh.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>

#include "server/geometry/hash_internal.h"
#include "tests/geometry/geometry_test_util.h"

namespace democap::geometry {
namespace {

using ::testing::AllOf;
using testing::CanonicalFaces;
using ::testing::HasSubstr;
using testing::ScratchDir;
using testing::WriteText;

// A closed box, 20 × 40 × 60 mm, off the origin; every coordinate an integer
// number of millimetres, so exactly representable in the float32 that STL,
// glTF and assimp store.
TriangleMesh ReferencePart() {
  return TransformMesh(MakeBox({0.010, 0.020, 0.030}),
                       Eigen::Affine3d(Eigen::Translation3d(0.005, -0.007, 0.011)));
}

TEST(Primitives, AreClosedOutwardAndHaveTheDocumentedSize) {
  struct Case {
    const char* name;
    TriangleMesh mesh;
    size_t triangles;
    double area_m2;
    double volume_m3;
    double tolerance;  // relative; tessellated shapes are below the smooth ones
  };
  const double pi = std::numbers::pi;
  const Case cases[] = {
      {"box", MakeBox({0.01, 0.02, 0.03}), 12, 8 * (2e-4 + 6e-4 + 3e-4), 8 * 6e-6, 1e-12},
      {"cylinder", MakeCylinder(0.01, 0.02, 256), 1024, 2 * pi * 1e-4 + 2 * pi * 0.01 * 0.04,
       pi * 1e-4 * 0.04, 1e-3},
      {"icosphere", MakeIcosphere(0.05, 4), 5120, 4 * pi * 0.0025, 4.0 / 3 * pi * 1.25e-4, 5e-3},
      {"torus", MakeTorus(0.03, 0.01, 100, 50), 10000, 4 * pi * pi * 0.03 * 0.01,
       2 * pi * pi * 0.03 * 1e-4, 5e-3},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    EXPECT_EQ(c.mesh.triangles.size(), c.triangles);
    EXPECT_TRUE(ValidateMesh(c.mesh, c.name).ok());
    const MeshTopology topology = AnalyzeTopology(c.mesh);
    EXPECT_TRUE(topology.closed()) << topology.Describe();
    EXPECT_NEAR(SurfaceArea(c.mesh), c.area_m2, c.tolerance * c.area_m2);
    EXPECT_GT(SignedVolume(c.mesh), 0.0);  // outward
    EXPECT_NEAR(SignedVolume(c.mesh), c.volume_m3, c.tolerance * c.volume_m3);
  }
}

TEST(Topology, CountsBoundaryInconsistentAndNonManifoldEdges) {
  TriangleMesh open = MakeBox({1, 1, 1});
  open.triangles.pop_back();
  MeshTopology t = AnalyzeTopology(open);
  EXPECT_FALSE(t.closed());
  EXPECT_EQ(t.boundary_edges, 3);
  EXPECT_EQ(t.Describe(), "open: 3 boundary edges");

  TriangleMesh flipped = MakeBox({1, 1, 1});
  std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
  t = AnalyzeTopology(flipped);
  EXPECT_EQ(t.inconsistent_edges, 3);
  EXPECT_EQ(t.boundary_edges, 0);

  TriangleMesh fin = MakeBox({1, 1, 1});  // a third triangle on edge 0–4
  fin.vertices_m.emplace_back(-2, -2, 0);
  fin.triangles.emplace_back(0, 4, 8);
  t = AnalyzeTopology(fin);
  EXPECT_EQ(t.non_manifold_edges, 1);
  EXPECT_EQ(t.boundary_edges, 2);
  EXPECT_EQ(t.edges, 18 + 2);
}

TEST(TransformMesh, MirroringKeepsOutwardWinding) {
  const TriangleMesh box = MakeBox({1, 2, 3});
  const TriangleMesh mirrored = TransformMesh(box, Eigen::Affine3d(Eigen::Scaling(-1.0, 1.0, 1.0)));
  EXPECT_NEAR(SignedVolume(mirrored), 48.0, 1e-12);
}

TEST(MeshHash, IsStableAndSensitiveToGeometryAndConnectivity) {
  // FNV-1a 64 reference vectors (Fowler/Noll/Vo test suite).
  internal::Fnv1a64 empty;
  EXPECT_EQ(empty.value(), 0xcbf29ce484222325ull);
  internal::Fnv1a64 a;
  a.String("a");
  EXPECT_EQ(a.value(), 0xaf63dc4c8601ec8cull);

  const TriangleMesh box = MakeBox({0.01, 0.02, 0.03});
  const std::string h = MeshHash(box);
  EXPECT_EQ(h.size(), 16u);
  EXPECT_EQ(h, MeshHash(MakeBox({0.01, 0.02, 0.03})));
  // Golden value: the key of every on-disk collider cache; it must not drift
  // between builds or platforms.
  EXPECT_EQ(h, "1bfb5b7024e109b1");  // also computed independently in Python

  TriangleMesh moved = box;
  moved.vertices_m[3].x() = std::nextafter(moved.vertices_m[3].x(), 1.0);
  EXPECT_NE(MeshHash(moved), h);
  TriangleMesh rewound = box;
  std::swap(rewound.triangles[5][1], rewound.triangles[5][2]);
  EXPECT_NE(MeshHash(rewound), h);
  TriangleMesh negative_zero;
  negative_zero.vertices_m = {{0.0, 1.0, 2.0}};
  TriangleMesh positive_zero = negative_zero;
  negative_zero.vertices_m[0].x() = -0.0;
  EXPECT_EQ(MeshHash(negative_zero), MeshHash(positive_zero));
}

TEST(ValidateMesh, NamesTheCause) {
  TriangleMesh nan = MakeBox({1, 1, 1});
  nan.vertices_m[2].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ValidateMesh(nan, "part").message(),
              HasSubstr("part: degenerate: non-finite coordinate in vertex 2"));

  TriangleMesh line;
  line.vertices_m = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  line.triangles = {{0, 1, 2}, {1, 2, 3}};
  EXPECT_EQ(ValidateMesh(line, "part").message(), "part: degenerate: all vertices collinear");

  TriangleMesh slivers;  // two zero-area triangles on different lines
  slivers.vertices_m = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 1, 0}, {0, 2, 0}};
  slivers.triangles = {{0, 1, 2}, {0, 3, 4}};
  EXPECT_EQ(ValidateMesh(slivers, "part").message(), "part: degenerate: zero surface area");

  TriangleMesh bad_index = MakeBox({1, 1, 1});
  bad_index.triangles[4][1] = 8;
  EXPECT_EQ(ValidateMesh(bad_index, "part").message(), "part: triangle 4 references vertex 8 of 8");

  EXPECT_EQ(ValidateMesh(TriangleMesh{}, "part").message(), "part: no triangles");
  EXPECT_TRUE(ValidateMesh(MakeBox({1, 1, 1}), "part").ok());
}

class LoadMeshFormats : public ::testing::Test {
 protected:
  // Writes the reference part in millimetres in the given format.
  std::string Write(const std::string& file, const std::string& bytes) {
    const auto path = dir_ / file;
    WriteText(path, bytes);
    return path.string();
  }
  std::filesystem::path dir_ = ScratchDir();
};

TEST_F(LoadMeshFormats, ObjStlPlyAndGltfGiveIdenticalGeometry) {
  const TriangleMesh part = ReferencePart();
  const std::string files[] = {
      Write("part.obj", testing::ToObj(part, 1000.0)),
      Write("part.stl", testing::ToBinaryStl(part, 1000.0)),
      Write("part.ply", testing::ToAsciiPly(part, 1000.0)),
      Write("part.gltf", testing::ToGltf(part, 1000.0)),
  };
  std::vector<std::vector<testing::Face>> faces;
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    const Result<TriangleMesh> mesh = LoadMesh(file, 0.001);
    ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
    // Welding undoes STL's per-facet vertices; the part stays closed.
    EXPECT_EQ(mesh->vertices_m.size(), 8u);
    EXPECT_EQ(mesh->triangles.size(), 12u);
    EXPECT_TRUE(AnalyzeTopology(*mesh).closed());
    EXPECT_NEAR(SignedVolume(*mesh), 0.02 * 0.04 * 0.06, 1e-15);
    for (size_t i = 0; i < part.vertices_m.size(); ++i) {
      // Same positions as the in-memory part (to the rounding of × 0.001).
      double best = 1.0;
      for (const auto& v : mesh->vertices_m) best = std::min(best, (v - part.vertices_m[i]).norm());
      EXPECT_LT(best, 1e-15);
    }
    faces.push_back(CanonicalFaces(*mesh));
  }
  for (size_t i = 1; i < faces.size(); ++i) {
    EXPECT_EQ(faces[i], faces[0]) << files[i] << " differs from " << files[0];
  }
}

TEST_F(LoadMeshFormats, ObjQuadsAreTriangulated) {
  const std::string file =
      Write("quads.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
            "v 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
            "f 1 5 7 3\nf 2 4 8 6\nf 1 2 6 5\nf 3 7 8 4\nf 1 3 4 2\nf 5 6 8 7\n");
  const Result<TriangleMesh> mesh = LoadMesh(file, 0.01);
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->triangles.size(), 12u);
  EXPECT_TRUE(AnalyzeTopology(*mesh).closed());
  EXPECT_NEAR(SignedVolume(*mesh), 1e-6, 1e-18);
}

TEST_F(LoadMeshFormats, GltfNodesAreMergedWithTheirTransforms) {
  // One mesh instanced twice: moved 100 mm along x, and mirrored in x.
  const TriangleMesh part = ReferencePart();
  const std::string file =
      Write("two.gltf", testing::ToGltf(part, 1000.0,
                                        {R"("translation": [100, 0, 0])",
                                         R"("scale": [-1, 1, 1], "translation": [-100, 0, 0])"}));
  const Result<TriangleMesh> mesh = LoadMesh(file, 0.001);
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->triangles.size(), 24u);
  EXPECT_TRUE(AnalyzeTopology(*mesh).closed());
  // Both copies outward, so volumes add (a mirror that kept its winding would
  // cancel the first copy).
  EXPECT_NEAR(SignedVolume(*mesh), 2 * 0.02 * 0.04 * 0.06, 1e-15);
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh->vertices_m) box.extend(v);
  EXPECT_NEAR(box.min().x(), -0.1 - 0.005 - 0.01, 1e-12);
  EXPECT_NEAR(box.max().x(), 0.1 + 0.005 + 0.01, 1e-12);
}

TEST_F(LoadMeshFormats, ErrorsNameTheFileAndTheCause) {
  const std::string missing = (dir_ / "missing.obj").string();
  Result<TriangleMesh> r = LoadMesh(missing, 1.0);
  EXPECT_EQ(r.status().code(), Code::kNotFound);
  EXPECT_EQ(r.status().message(), "mesh \"" + missing + "\": file not found");

  const std::string empty = Write("empty.stl", "");
  r = LoadMesh(empty, 1.0);
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "mesh \"" + empty + "\": empty file");

  const std::string junk = Write("junk.qqq", "this is not a mesh\n");
  r = LoadMesh(junk, 1.0);
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(r.status().message(), AllOf(HasSubstr(junk), HasSubstr(": unreadable: ")));

  const std::string bad_stl = Write(
      "truncated.stl", testing::ToBinaryStl(ReferencePart(), 1000.0).substr(0, 84 + 50 * 3 + 7));
  r = LoadMesh(bad_stl, 1.0);
  EXPECT_THAT(r.status().message(), AllOf(HasSubstr(bad_stl), HasSubstr(": unreadable: ")));

  const std::string lines = Write("lines.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2\nl 2 3\n");
  r = LoadMesh(lines, 1.0);
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(r.status().message(), AllOf(HasSubstr(lines), HasSubstr("no triangles")));

  const std::string collinear =
      Write("collinear.obj", "v 0 0 0\nv 1 1 1\nv 2 2 2\nv 3 3 3\nf 1 2 3\nf 2 3 4\n");
  r = LoadMesh(collinear, 1.0);
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "mesh \"" + collinear + "\": degenerate: all vertices collinear");

  const std::string flat = Write("flat.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "property list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n");
  r = LoadMesh(flat, 1.0);
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(r.status().message(), AllOf(HasSubstr(flat), HasSubstr("degenerate")));

  r = LoadMesh(dir_.string(), 1.0);
  EXPECT_EQ(r.status().code(), Code::kIoError);
  EXPECT_THAT(r.status().message(), HasSubstr("not a regular file"));

  const std::string good = Write("good.obj", testing::ToObj(ReferencePart(), 1.0));
  r = LoadMesh(good, 0.0);
  EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("scale_to_m must be finite and positive"));
}

}  // namespace
}  // namespace democap::geometry
