#include "server/analysis/contact_points.h"

#include <random>

#include <gtest/gtest.h>

namespace democap::analysis {
namespace {

using Eigen::Vector3d;

// An axis-aligned box of half extents h centred at the origin, 12 triangles.
PartMesh Box(const Vector3d& h) {
  PartMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices_m.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(),
                              (i & 4 ? 1 : -1) * h.z());
  const uint32_t faces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                                {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  for (const auto& f : faces) {
    for (uint32_t k : {f[0], f[1], f[2], f[0], f[2], f[3]}) m.indices.push_back(k);
  }
  return m;
}

TEST(ClosestPointOnTriangle, NeverFartherThanAnyPointOfTheTriangle) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const Vector3d p = 2 * Vector3d(u(rng), u(rng), u(rng));
    const Vector3d q = ClosestPointOnTriangle(p, a, b, c);
    // q is in the triangle: its barycentric coordinates are in [0, 1].
    const Vector3d n = (b - a).cross(c - a);
    EXPECT_NEAR(n.normalized().dot(q - a), 0, 1e-12);
    double best = 1e9;
    const int N = 60;
    for (int i = 0; i <= N; ++i)
      for (int j = 0; i + j <= N; ++j) {
        const Vector3d s = a + (b - a) * i / N + (c - a) * j / N;
        best = std::min(best, (s - p).norm());
      }
    const double d = (q - p).norm();
    EXPECT_LE(d, best + 1e-12);
    EXPECT_GT(d, best - 2.0 / N * 2);  // the grid comes within its spacing
  }
}

TEST(ClosestPointOnTriangle, RegionsAndDegenerate) {
  const Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(ClosestPointOnTriangle({0.2, 0.2, 3}, a, b, c).isApprox(Vector3d(0.2, 0.2, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({-1, -1, 0}, a, b, c).isApprox(a));
  EXPECT_TRUE(ClosestPointOnTriangle({0.5, -2, 1}, a, b, c).isApprox(Vector3d(0.5, 0, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({1, 1, 0}, a, b, c).isApprox(Vector3d(0.5, 0.5, 0)));
  // Collinear: the nearest point of the segment.
  EXPECT_TRUE(
      ClosestPointOnTriangle({0.5, 1, 0}, a, b, Vector3d(2, 0, 0)).isApprox(Vector3d(0.5, 0, 0)));
}

TEST(NearestMeshContact, TiltedCapsuleAboveABoxTouchesBelowItsLowerEnd) {
  const PartMesh box = Box({0.02, 0.01, 0.015});
  // From 6 mm above the top face at x = 5 mm, rising to 30 mm: radius 5 mm.
  const Capsule cap{{0.005, 0.016, 0.003}, {-0.01, 0.04, 0.003}, 0.005};
  auto c = NearestMeshContact(box, {cap});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_NEAR(c->gap_m, 0.001, 1e-9);
  EXPECT_TRUE(c->point_m.isApprox(Vector3d(0.005, 0.01, 0.003), 1e-6));
  // Pressed 1.5 mm into the side face: negative gap, point on that face.
  const Capsule side{{0.0235, 0.0, 0.0}, {0.06, 0.0, 0.0}, 0.005};
  auto s = NearestMeshContact(box, {cap, side});
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->gap_m, -0.0015, 1e-9);
  EXPECT_NEAR(s->point_m.x(), 0.02, 1e-12);
  EXPECT_NEAR(s->point_m.y(), 0.0, 1e-6);
}

TEST(NearestMeshContact, ASphereAtACornerMeetsTheCorner) {
  const PartMesh box = Box({0.01, 0.01, 0.01});
  const Vector3d p(0.02, 0.02, 0.02);
  auto c = NearestMeshContact(box, {{p, p, 0.004}});
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->point_m.isApprox(Vector3d(0.01, 0.01, 0.01), 1e-12));
  EXPECT_NEAR(c->gap_m, std::sqrt(3.0) * 0.01 - 0.004, 1e-12);
}

TEST(NearestMeshContact, BadInput) {
  PartMesh box = Box({0.01, 0.01, 0.01});
  const Capsule cap{{0, 0.02, 0}, {0, 0.03, 0}, 0.004};
  EXPECT_FALSE(NearestMeshContact(PartMesh{}, {cap}).ok());
  EXPECT_FALSE(NearestMeshContact(box, {}).ok());
  box.indices.push_back(99);
  box.indices.push_back(0);
  box.indices.push_back(1);
  EXPECT_FALSE(NearestMeshContact(box, {cap}).ok());
}

}  // namespace
}  // namespace democap::analysis
