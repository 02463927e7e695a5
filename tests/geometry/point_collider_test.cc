#include "server/geometry/point_collider.h"

#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "server/geometry/sample_elimination_internal.h"
#include "tests/geometry/geometry_test_util.h"

namespace democap::geometry {
namespace {

using testing::DistanceToMesh;
using ::testing::HasSubstr;
using testing::WindingNumber;

constexpr double kR = kDefaultSphereRadiusM;

struct Shape {
  const char* name;
  TriangleMesh mesh;
};

// The three shapes plus a translated, rotated copy (nothing may
// depend on the part sitting at the origin).
std::vector<Shape> Shapes() {
  return {
      {"cube_4cm", MakeBox({0.02, 0.02, 0.02})},
      {"torus_10k", MakeTorus(0.03, 0.01, 100, 50)},
      {"plate_60x40x5mm", MakeBox({0.03, 0.02, 0.0025})},
      {"posed_cube",
       TransformMesh(MakeBox({0.02, 0.02, 0.02}),
                     Eigen::Translation3d(0.4, -0.3, 1.2) *
                         Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -2, 0.5).normalized()))},
  };
}

// Facts every collider on a closed mesh with no feature thinner than 2r must
// satisfy, each checked against brute force rather than the library's BVH.
void ExpectColliderFacts(const TriangleMesh& mesh, const PointColliderOptions& options,
                         const PointCollider& c) {
  const int n = options.count;
  // Count within ±2 % (elimination stops at exactly n).
  EXPECT_GE(static_cast<int>(c.centres_m.size()), n - n / 50);
  EXPECT_LE(static_cast<int>(c.centres_m.size()), n + n / 50);
  ASSERT_EQ(c.normals.size(), c.centres_m.size());
  ASSERT_EQ(c.surface_points_m.size(), c.centres_m.size());
  EXPECT_EQ(c.radius_m, options.sphere_radius_m);
  EXPECT_TRUE(c.closed_mesh);

  const double r_max = internal::MaxPoissonDiskRadius(SurfaceArea(mesh), n);
  EXPECT_DOUBLE_EQ(c.poisson_radius_m, r_max);
  double closest = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < c.surface_points_m.size(); ++i) {
    for (size_t j = i + 1; j < c.surface_points_m.size(); ++j) {
      closest = std::min(closest, (c.surface_points_m[i] - c.surface_points_m[j]).norm());
    }
  }
  // The bound, and the stronger one this implementation achieves:
  // relative radius ρ = closest / (2 r_max) above 0.6 (measured 0.68-0.70
  // on these shapes).
  EXPECT_GE(closest, 0.75 * r_max);
  EXPECT_GE(closest, 1.2 * r_max);
  EXPECT_DOUBLE_EQ(c.min_sample_distance_m, closest);

  const double r = options.sphere_radius_m;
  const double eps = 1e-6;
  double min_clearance = std::numeric_limits<double>::infinity();
  double max_clearance = 0.0;
  for (size_t i = 0; i < c.centres_m.size(); ++i) {
    const Eigen::Vector3d& v = c.surface_points_m[i];
    const Eigen::Vector3d& normal = c.normals[i];
    ASSERT_LT(DistanceToMesh(v, mesh), 1e-12) << "sample " << i << " is off the surface";
    ASSERT_NEAR(normal.norm(), 1.0, 1e-12);
    // Outward: just outside along the normal, just inside against it.
    ASSERT_NEAR(WindingNumber(v + eps * normal, mesh), 0.0, 1e-6) << "sample " << i;
    ASSERT_NEAR(WindingNumber(v - eps * normal, mesh), 1.0, 1e-6) << "sample " << i;
    // Centre inside, at distance r (±10 %) from the whole surface.
    const double d = DistanceToMesh(c.centres_m[i], mesh);
    ASSERT_NEAR(WindingNumber(c.centres_m[i], mesh), 1.0, 1e-6) << "centre " << i;
    ASSERT_NEAR(d, r, 0.1 * r) << "centre " << i;
    min_clearance = std::min(min_clearance, d);
    max_clearance = std::max(max_clearance, d);
    // The sphere still touches the surface near its own sample.
    ASSERT_LT((c.centres_m[i] - v).norm(), 2.0 * r) << "centre " << i;
  }
  // Tighter than the issue asks: the correction converges to 1e-6 r.
  EXPECT_GT(min_clearance, r * (1.0 - 1e-5));
  EXPECT_LE(max_clearance, r * (1.0 + 1e-9));
  EXPECT_NEAR(c.min_clearance_m, min_clearance, 1e-12);
  std::cout << "  count " << c.centres_m.size() << ", r_max " << r_max * 1e3 << " mm, closest pair "
            << closest * 1e3 << " mm (rho " << closest / (2 * r_max) << "), clearance "
            << min_clearance * 1e3 << "-" << max_clearance * 1e3 << " mm\n";
}

TEST(PointCollider, SatisfiesTheSamplingFactsOnCubeTorusAndPlate) {
  for (const Shape& s : Shapes()) {
    for (const int count : {kAccuratePointCount, kFastPointCount}) {
      SCOPED_TRACE(std::string(s.name) + " n=" + std::to_string(count));
      std::cout << s.name << " n=" << count << "\n";
      const PointColliderOptions options{.count = count, .sphere_radius_m = kR, .seed = 1};
      const Result<PointCollider> c = BuildPointCollider(s.mesh, options);
      ASSERT_TRUE(c.ok()) << c.status().ToString();
      ExpectColliderFacts(s.mesh, options, *c);
    }
  }
}

TEST(PointCollider, PlainStepThreeWouldProtrudeAtEdges) {
  // Why the clearance correction exists: with V' = V − N r alone, centres
  // near the cube's edges are closer than r to the neighbouring face. This
  // shows that the facts above are not trivially true of any placement.
  const TriangleMesh cube = MakeBox({0.02, 0.02, 0.02});
  const Result<PointCollider> c = BuildPointCollider(cube, {});
  ASSERT_TRUE(c.ok());
  int protruding = 0;
  int moved = 0;
  for (size_t i = 0; i < c->centres_m.size(); ++i) {
    const Eigen::Vector3d plain = c->surface_points_m[i] - kR * c->normals[i];
    if (DistanceToMesh(plain, cube) < 0.9 * kR) ++protruding;
    if ((plain - c->centres_m[i]).norm() > 1e-9) ++moved;
  }
  // Band within 0.9 r of an edge on each face: 1 − (1 − 2·1.8/40)² ≈ 17 %
  // of the area; 149 of the 1000 samples with seed 1.
  EXPECT_GT(protruding, 100);
  EXPECT_LT(protruding, 300);
  EXPECT_GE(moved, protruding);
  EXPECT_LT(moved, 400);  // samples away from edges keep V − N r exactly
}

TEST(PointCollider, ThinSheetCentresSitMidwayAndReportTheirClearance) {
  // 1 mm thick, thinner than 2r = 4 mm: no point has clearance r.
  const TriangleMesh sheet = MakeBox({0.025, 0.025, 0.0005});
  const Result<PointCollider> c = BuildPointCollider(sheet, {.count = 400});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->centres_m.size(), 400u);
  double min_clearance = 1.0;
  for (const auto& centre : c->centres_m) {
    ASSERT_NEAR(WindingNumber(centre, sheet), 1.0, 1e-6);  // still inside
    const double d = DistanceToMesh(centre, sheet);
    ASSERT_LE(d, 0.0005 + 1e-12);
    min_clearance = std::min(min_clearance, d);
  }
  EXPECT_NEAR(c->min_clearance_m, min_clearance, 1e-12);
  // Mid-plane except near the rim, where the rim is closer.
  EXPECT_LT(c->min_clearance_m, kR);
  int midway = 0;
  for (const auto& centre : c->centres_m) midway += std::abs(centre.z()) < 1e-9;
  EXPECT_GT(midway, 300);
}

TEST(PointCollider, InvertedWindingStillGivesOutwardNormals) {
  TriangleMesh inside_out = MakeBox({0.02, 0.02, 0.02});
  for (auto& t : inside_out.triangles) std::swap(t[1], t[2]);
  const Result<PointCollider> c = BuildPointCollider(inside_out, {.count = 200});
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->closed_mesh);
  for (size_t i = 0; i < c->centres_m.size(); ++i) {
    // The winding number is −1 inside an inward mesh.
    ASSERT_NEAR(WindingNumber(c->surface_points_m[i] + 1e-6 * c->normals[i], inside_out), 0.0,
                1e-6);
    ASSERT_NEAR(WindingNumber(c->centres_m[i], inside_out), -1.0, 1e-6);
    ASSERT_NEAR(DistanceToMesh(c->centres_m[i], inside_out), kR, 1e-5 * kR);
  }
}

TEST(PointCollider, OpenMeshTakesTheWindingAsGiven) {
  TriangleMesh open = MakeBox({0.02, 0.02, 0.02});
  open.triangles.pop_back();
  open.triangles.pop_back();  // no +z face
  const Result<PointCollider> c = BuildPointCollider(open, {.count = 200});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_FALSE(c->closed_mesh);
  EXPECT_EQ(c->centres_m.size(), 200u);
  for (size_t i = 0; i < c->centres_m.size(); ++i) {
    EXPECT_LT(c->surface_points_m[i].z(), 0.02 - 1e-12);  // nothing sampled on the missing face
    // Against the face normal, which for this box is still inward.
    EXPECT_LT(c->centres_m[i].cwiseAbs().maxCoeff(), 0.02);
  }
}

TEST(PointCollider, SameSeedSameSpheresOtherSeedOthers) {
  const TriangleMesh torus = MakeTorus(0.03, 0.01, 100, 50);
  const Result<PointCollider> a = BuildPointCollider(torus, {.seed = 42});
  const Result<PointCollider> b = BuildPointCollider(torus, {.seed = 42});
  const Result<PointCollider> other = BuildPointCollider(torus, {.seed = 43});
  ASSERT_TRUE(a.ok() && b.ok() && other.ok());
  EXPECT_TRUE(*a == *b);  // bit for bit
  int shared = 0;
  for (const auto& p : a->surface_points_m) {
    shared += std::find(other->surface_points_m.begin(), other->surface_points_m.end(), p) !=
              other->surface_points_m.end();
  }
  EXPECT_EQ(shared, 0);
}

TEST(PointCollider, CompoundHasOneSphereOfRadiusRPerCentre) {
  const TriangleMesh cube = MakeBox({0.02, 0.02, 0.02});
  const Result<PointCollider> c =
      BuildPointCollider(cube, {.count = 300, .sphere_radius_m = 0.003});
  ASSERT_TRUE(c.ok());
  const Eigen::Isometry3d T_body_mesh(Eigen::Translation3d(0.001, 0.002, -0.003) *
                                      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  std::unique_ptr<PointColliderShape> holder = MakeCompoundShape(*c, T_body_mesh);
  PointColliderShape moved = std::move(*holder);  // shape() survives a move
  holder.reset();
  btCompoundShape* compound = moved.shape();
  ASSERT_NE(compound, nullptr);
  ASSERT_EQ(compound->getNumChildShapes(), 300);
  for (int i = 0; i < compound->getNumChildShapes(); ++i) {
    const btCollisionShape* child = compound->getChildShape(i);
    ASSERT_EQ(child->getShapeType(), SPHERE_SHAPE_PROXYTYPE);
    ASSERT_EQ(child, &moved.sphere());  // one shared shape
    EXPECT_FLOAT_EQ(static_cast<const btSphereShape*>(child)->getRadius(), 0.003f);
    const btVector3& o = compound->getChildTransform(i).getOrigin();
    const Eigen::Vector3d expected = T_body_mesh * c->centres_m[i];
    EXPECT_NEAR(o.x(), expected.x(), 1e-7);
    EXPECT_NEAR(o.y(), expected.y(), 1e-7);
    EXPECT_NEAR(o.z(), expected.z(), 1e-7);
  }
  // The union of spheres fits the cube: its bounding box is the cube's.
  btTransform identity;
  identity.setIdentity();
  const std::unique_ptr<PointColliderShape> local = MakeCompoundShape(*c);
  btVector3 lo, hi;
  local->shape()->getAabb(identity, lo, hi);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(hi[k], 0.02 + 1e-6);
    EXPECT_GT(hi[k], 0.02 - 1e-4);
    EXPECT_GT(lo[k], -0.02 - 1e-6);
  }
}

TEST(PointCollider, RejectsBadOptionsAndMeshes) {
  const TriangleMesh cube = MakeBox({0.02, 0.02, 0.02});
  Result<PointCollider> c = BuildPointCollider(cube, {.count = 0});
  EXPECT_EQ(c.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(c.status().message(), HasSubstr("count must be in 1..200000, got 0"));
  c = BuildPointCollider(cube, {.sphere_radius_m = std::nan("")});
  EXPECT_THAT(c.status().message(), HasSubstr("sphere_radius_m must be finite and positive"));
  c = BuildPointCollider(TriangleMesh{}, {});
  EXPECT_EQ(c.status().message(), "point collider: mesh: no triangles");
  c = BuildPointCollider(cube, {.count = 1});
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->centres_m.size(), 1u);
  EXPECT_TRUE(std::isinf(c->min_sample_distance_m));
}

}  // namespace
}  // namespace democap::geometry
