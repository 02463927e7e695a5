#include "server/geometry/mass_properties.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace democap::geometry {
namespace {

using ::testing::HasSubstr;

constexpr double kSteel = 7850.0;  // kg/m³

// |a − b| relative to the largest entry of b.
double RelativeError(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

Eigen::Matrix3d BoxInertia(double mass, const Eigen::Vector3d& full) {
  const Eigen::Vector3d s = full.cwiseProduct(full);
  return (mass / 12.0) * Eigen::Vector3d(s.y() + s.z(), s.x() + s.z(), s.x() + s.y()).asDiagonal();
}

Eigen::Affine3d SomePose() {
  return Eigen::Translation3d(0.3, -0.2, 0.7) *
         Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
}

TEST(MassProperties, BoxMatchesClosedForm) {
  const Eigen::Vector3d full(0.02, 0.04, 0.06);
  const Result<MassProperties> p = ComputeMassProperties(MakeBox(full / 2), Density{kSteel});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  const double volume = full.prod();
  EXPECT_NEAR(p->volume_m3, volume, 1e-15 * volume);
  EXPECT_NEAR(p->mass_kg, kSteel * volume, 1e-12 * kSteel * volume);
  EXPECT_LT(p->com_m.norm(), 1e-17);
  EXPECT_LT(RelativeError(p->inertia_com_kg_m2, BoxInertia(p->mass_kg, full)), 1e-12);
  EXPECT_EQ(p->source, MassSource::kClosedMesh);
  EXPECT_FALSE(p->winding_inverted);
  EXPECT_EQ(p->warning, "");
}

TEST(MassProperties, RotatedAndMovedBoxRotatesTheTensor) {
  // Off the origin and off the axes: catches a wrong sign on the products of
  // inertia and a missing parallel-axis shift.
  const Eigen::Vector3d full(0.02, 0.04, 0.06);
  const Eigen::Affine3d T = SomePose();
  const Result<MassProperties> p =
      ComputeMassProperties(TransformMesh(MakeBox(full / 2), T), Mass{1.5});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_DOUBLE_EQ(p->mass_kg, 1.5);
  EXPECT_LT((p->com_m - T.translation()).norm(), 1e-13);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Matrix3d expected = R * BoxInertia(1.5, full) * R.transpose();
  EXPECT_LT(RelativeError(p->inertia_com_kg_m2, expected), 1e-9);
  EXPECT_GT(std::abs(expected(0, 1)), 1e-5 * expected.maxCoeff());  // the case is not trivial

  const PrincipalInertia principal = PrincipalAxes(p->inertia_com_kg_m2);
  const Eigen::Matrix3d D = BoxInertia(1.5, full);
  EXPECT_NEAR(principal.moments_kg_m2[0], D(2, 2), 1e-9 * D(0, 0));  // smallest: about z
  EXPECT_NEAR(principal.moments_kg_m2[2], D(0, 0), 1e-9 * D(0, 0));
  EXPECT_NEAR(principal.R_mesh_principal.determinant(), 1.0, 1e-12);
  EXPECT_LT(RelativeError(principal.R_mesh_principal * principal.moments_kg_m2.asDiagonal() *
                              principal.R_mesh_principal.transpose(),
                          p->inertia_com_kg_m2),
            1e-9);
  EXPECT_NEAR(std::abs(principal.R_mesh_principal.col(0).dot(R.col(2))), 1.0, 1e-9);

  // In the principal frame the COM is the origin and the tensor is diagonal.
  const Eigen::Isometry3d T_mesh_body = PrincipalFrame(*p);
  EXPECT_LT((T_mesh_body.inverse() * p->com_m).norm(), 1e-15);
  const Eigen::Matrix3d in_body =
      T_mesh_body.linear().transpose() * p->inertia_com_kg_m2 * T_mesh_body.linear();
  EXPECT_LT(RelativeError(in_body, Eigen::Matrix3d(principal.moments_kg_m2.asDiagonal())), 1e-9);
}

TEST(MassProperties, CornerTetrahedronMatchesClosedForm) {
  // Vertices 0, a·x, b·y, c·z; unit density: V = abc/6, centroid (a, b, c)/4,
  // about the centroid Ixx = abc(b² + c²)/160 and Ixy = +a²b²c/480
  // (−(∫xy − V·cx·cy) with ∫xy = a²b²c/120).
  const double a = 0.03, b = 0.05, c = 0.07;
  TriangleMesh tet;
  tet.vertices_m = {{0, 0, 0}, {a, 0, 0}, {0, b, 0}, {0, 0, c}};
  tet.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const Result<MassProperties> p = ComputeMassProperties(tet, Density{1.0});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  const double v = a * b * c / 6;
  EXPECT_NEAR(p->volume_m3, v, 1e-14 * v);
  EXPECT_LT((p->com_m - Eigen::Vector3d(a, b, c) / 4).norm(), 1e-15);
  Eigen::Matrix3d expected;
  expected << a * b * c * (b * b + c * c) / 160, a * a * b * b * c / 480, a * a * b * c * c / 480,
      a * a * b * b * c / 480, a * b * c * (a * a + c * c) / 160, a * b * b * c * c / 480,
      a * a * b * c * c / 480, a * b * b * c * c / 480, a * b * c * (a * a + b * b) / 160;
  EXPECT_LT(RelativeError(p->inertia_com_kg_m2, expected), 1e-11);
}

TEST(MassProperties, IcosphereConvergesToTheSphere) {
  // Inscribed polyhedron: error O(h²), about 4× smaller per subdivision;
  // icosahedral symmetry makes the tensor exactly isotropic at every level.
  const double radius = 0.05;
  const double volume = 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  const Eigen::Vector3d centre(0.1, -0.2, 0.3);
  double previous_error = 1.0;
  for (int level = 1; level <= 5; ++level) {
    SCOPED_TRACE(level);
    const TriangleMesh mesh =
        TransformMesh(MakeIcosphere(radius, level), Eigen::Affine3d(Eigen::Translation3d(centre)));
    const Result<MassProperties> p = ComputeMassProperties(mesh, Mass{2.0});
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    const double error = std::abs(p->volume_m3 - volume) / volume;
    EXPECT_LT(error, 0.3 * previous_error);
    previous_error = error;
    EXPECT_LT((p->com_m - centre).norm(), 1e-14);
    const double sphere_moment = 0.4 * 2.0 * radius * radius;
    const Eigen::Matrix3d& I = p->inertia_com_kg_m2;
    EXPECT_LT(RelativeError(I, Eigen::Matrix3d::Identity() * I(0, 0)), 1e-11);
    EXPECT_NEAR(I(0, 0), sphere_moment, 2.5 * error * sphere_moment);
  }
  EXPECT_LT(previous_error, 1e-3);  // level 5, 20480 triangles
}

TEST(MassProperties, InvertedWindingIsCorrectedAndFlagged) {
  const Eigen::Vector3d full(0.02, 0.04, 0.06);
  TriangleMesh inside_out = TransformMesh(MakeBox(full / 2), SomePose());
  for (auto& t : inside_out.triangles) std::swap(t[1], t[2]);
  const Result<MassProperties> right =
      ComputeMassProperties(TransformMesh(MakeBox(full / 2), SomePose()), Density{kSteel});
  const Result<MassProperties> p = ComputeMassProperties(inside_out, Density{kSteel});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_TRUE(p->winding_inverted);
  EXPECT_EQ(p->source, MassSource::kClosedMesh);
  EXPECT_THAT(p->warning, HasSubstr("winding inverted"));
  EXPECT_NEAR(p->volume_m3, right->volume_m3, 1e-15 * right->volume_m3);
  EXPECT_NEAR(p->mass_kg, right->mass_kg, 1e-12 * right->mass_kg);
  EXPECT_LT((p->com_m - right->com_m).norm(), 1e-14);
  EXPECT_LT(RelativeError(p->inertia_com_kg_m2, right->inertia_com_kg_m2), 1e-12);
}

TEST(MassProperties, OpenMeshFallsBackToItsConvexHull) {
  // A box with one triangle missing: the hull of its vertices is the box.
  const Eigen::Vector3d full(0.02, 0.04, 0.06);
  TriangleMesh holed = TransformMesh(MakeBox(full / 2), SomePose());
  holed.triangles.erase(holed.triangles.begin() + 7);
  const Result<MassProperties> p = ComputeMassProperties(holed, Density{kSteel});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->source, MassSource::kConvexHull);
  EXPECT_EQ(p->warning,
            "mesh is open: 3 boundary edges: mass properties are those of its convex hull");
  EXPECT_NEAR(p->volume_m3, full.prod(), 1e-12 * full.prod());
  EXPECT_LT((p->com_m - SomePose().translation()).norm(), 1e-13);
  const Eigen::Matrix3d R = SomePose().linear();
  EXPECT_LT(RelativeError(p->inertia_com_kg_m2, R * BoxInertia(p->mass_kg, full) * R.transpose()),
            1e-9);

  // An open cup (cylinder without its top): integrated as the full cylinder,
  // i.e. more than the (undefined) solid of the open surface.
  TriangleMesh cup = MakeCylinder(0.02, 0.03, 64);
  std::erase_if(cup.triangles, [](const Eigen::Vector3i& t) { return t[0] == 2 * 64 + 1; });
  const Result<MassProperties> c = ComputeMassProperties(cup, Density{1000.0});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->source, MassSource::kConvexHull);
  EXPECT_NEAR(c->volume_m3, SignedVolume(MakeCylinder(0.02, 0.03, 64)), 1e-12);
  EXPECT_LT(c->com_m.norm(), 1e-12);

  // Inconsistent winding counts as open too.
  TriangleMesh flipped = MakeBox(full / 2);
  std::swap(flipped.triangles[3][1], flipped.triangles[3][2]);
  const Result<MassProperties> f = ComputeMassProperties(flipped, Density{kSteel});
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->source, MassSource::kConvexHull);
  EXPECT_THAT(f->warning, HasSubstr("inconsistent winding"));
  EXPECT_NEAR(f->volume_m3, full.prod(), 1e-12 * full.prod());
}

TEST(MassProperties, RejectsWhatHasNoMass) {
  TriangleMesh sheet;  // a flat, open square: its hull has no volume
  sheet.vertices_m = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  sheet.triangles = {{0, 1, 2}, {0, 2, 3}};
  Result<MassProperties> p = ComputeMassProperties(sheet, Density{1000.0});
  EXPECT_EQ(p.status().code(), Code::kFailedPrecondition);
  EXPECT_THAT(p.status().message(), HasSubstr("flat"));

  const TriangleMesh box = MakeBox({0.01, 0.01, 0.01});
  p = ComputeMassProperties(box, Density{-1.0});
  EXPECT_EQ(p.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(p.status().message(), HasSubstr("density must be finite and positive, got -1"));
  p = ComputeMassProperties(box, Mass{std::numeric_limits<double>::infinity()});
  EXPECT_EQ(p.status().code(), Code::kInvalidArgument);
  p = ComputeMassProperties(TriangleMesh{}, Mass{1.0});
  EXPECT_EQ(p.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(p.status().message(), HasSubstr("no triangles"));
}

}  // namespace
}  // namespace democap::geometry
