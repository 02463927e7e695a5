#include "server/geometry/mass_properties.h"

#include <LinearMath/btConvexHullComputer.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>
#include <vector>

namespace democap::geometry {
namespace {

// A solid smaller than this fraction of its bounding-box diagonal cubed is
// rounding noise (a flat sheet), not volume.
constexpr double kMinRelativeVolume = 1e-12;

// Integrals of 1, x, y, z, x², y², z², xy, yz, zx over the solid bounded by
// `triangles`, unit density, coordinates taken relative to `origin`.
// Eberly, "Polyhedral Mass Properties (Revisited)", §"Computing the integrals".
struct Integrals {
  double v[10] = {};
};

void Subexpressions(double w0, double w1, double w2, double& f1, double& f2, double& f3, double& g0,
                    double& g1, double& g2) {
  const double temp0 = w0 + w1;
  f1 = temp0 + w2;
  const double temp1 = w0 * w0;
  const double temp2 = temp1 + w1 * temp0;
  f2 = temp2 + w2 * f1;
  f3 = w0 * temp1 + w1 * temp2 + w2 * f2;
  g0 = f2 + w0 * (f1 + w0);
  g1 = f2 + w1 * (f1 + w1);
  g2 = f2 + w2 * (f1 + w2);
}

Integrals Integrate(const std::vector<Eigen::Vector3d>& vertices,
                    const std::vector<Eigen::Vector3i>& triangles, const Eigen::Vector3d& origin) {
  Integrals in;
  double* s = in.v;
  for (const auto& t : triangles) {
    const Eigen::Vector3d p0 = vertices[t[0]] - origin;
    const Eigen::Vector3d p1 = vertices[t[1]] - origin;
    const Eigen::Vector3d p2 = vertices[t[2]] - origin;
    const Eigen::Vector3d d = (p1 - p0).cross(p2 - p0);
    double f1x, f2x, f3x, g0x, g1x, g2x;
    double f1y, f2y, f3y, g0y, g1y, g2y;
    double f1z, f2z, f3z, g0z, g1z, g2z;
    Subexpressions(p0.x(), p1.x(), p2.x(), f1x, f2x, f3x, g0x, g1x, g2x);
    Subexpressions(p0.y(), p1.y(), p2.y(), f1y, f2y, f3y, g0y, g1y, g2y);
    Subexpressions(p0.z(), p1.z(), p2.z(), f1z, f2z, f3z, g0z, g1z, g2z);
    s[0] += d.x() * f1x;
    s[1] += d.x() * f2x;
    s[2] += d.y() * f2y;
    s[3] += d.z() * f2z;
    s[4] += d.x() * f3x;
    s[5] += d.y() * f3y;
    s[6] += d.z() * f3z;
    s[7] += d.x() * (p0.y() * g0x + p1.y() * g1x + p2.y() * g2x);
    s[8] += d.y() * (p0.z() * g0y + p1.z() * g1y + p2.z() * g2y);
    s[9] += d.z() * (p0.x() * g0z + p1.x() * g1z + p2.x() * g2z);
  }
  static constexpr double kMult[10] = {1.0 / 6,  1.0 / 24, 1.0 / 24,  1.0 / 24,  1.0 / 60,
                                       1.0 / 60, 1.0 / 60, 1.0 / 120, 1.0 / 120, 1.0 / 120};
  for (int i = 0; i < 10; ++i) s[i] *= kMult[i];
  return in;
}

// Volume, centroid and unit-density inertia about the centroid.
struct Solid {
  double volume = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_per_density = Eigen::Matrix3d::Zero();
};

Solid SolidFrom(const Integrals& in, const Eigen::Vector3d& origin) {
  const double* s = in.v;
  Solid solid;
  solid.volume = s[0];
  const Eigen::Vector3d c(s[1] / s[0], s[2] / s[0], s[3] / s[0]);
  const double m = s[0];
  Eigen::Matrix3d& I = solid.inertia_per_density;
  I(0, 0) = s[5] + s[6] - m * (c.y() * c.y() + c.z() * c.z());
  I(1, 1) = s[4] + s[6] - m * (c.z() * c.z() + c.x() * c.x());
  I(2, 2) = s[4] + s[5] - m * (c.x() * c.x() + c.y() * c.y());
  I(0, 1) = I(1, 0) = -(s[7] - m * c.x() * c.y());
  I(1, 2) = I(2, 1) = -(s[8] - m * c.y() * c.z());
  I(0, 2) = I(2, 0) = -(s[9] - m * c.z() * c.x());
  solid.centroid = origin + c;
  return solid;
}

Eigen::Vector3d BoxCentre(const std::vector<Eigen::Vector3d>& v, double* diagonal) {
  Eigen::AlignedBox3d box;
  for (const auto& p : v) box.extend(p);
  *diagonal = box.diagonal().norm();
  return box.center();
}

// The solid convex hull of the mesh's vertices, triangulated as fans of
// Bullet's planar hull faces. Hull vertices are taken from the input by
// original_vertex_index, so no precision is lost to btScalar (float).
void ConvexHull(const TriangleMesh& mesh, const Eigen::Vector3d& origin,
                std::vector<Eigen::Vector3d>* vertices, std::vector<Eigen::Vector3i>* triangles) {
  std::vector<double> coords;
  coords.reserve(3 * mesh.vertices_m.size());
  for (const auto& v : mesh.vertices_m) {
    for (int k = 0; k < 3; ++k) coords.push_back(v[k] - origin[k]);
  }
  btConvexHullComputer hull;
  hull.compute(coords.data(), 3 * sizeof(double), static_cast<int>(mesh.vertices_m.size()), 0, 0);
  vertices->clear();
  triangles->clear();
  for (int i = 0; i < hull.vertices.size(); ++i) {
    vertices->push_back(mesh.vertices_m[hull.original_vertex_index[i]]);
  }
  for (int f = 0; f < hull.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &hull.edges[hull.faces[f]];
    const int a = first->getSourceVertex();
    const btConvexHullComputer::Edge* e = first->getNextEdgeOfFace();
    int b = e->getSourceVertex();
    for (e = e->getNextEdgeOfFace(); e != first; e = e->getNextEdgeOfFace()) {
      const int c = e->getSourceVertex();
      triangles->emplace_back(a, b, c);
      b = c;
    }
  }
}

// Shape-only part: everything but the density.
Result<Solid> ComputeSolid(const TriangleMesh& mesh, MassSource* source, bool* inverted,
                           std::string* warning) {
  DEMOCAP_RETURN_IF_ERROR(ValidateMesh(mesh, "mass properties: mesh"));
  double diagonal = 0.0;
  const Eigen::Vector3d origin = BoxCentre(mesh.vertices_m, &diagonal);
  const double min_volume = kMinRelativeVolume * diagonal * diagonal * diagonal;
  const MeshTopology topology = AnalyzeTopology(mesh);
  *inverted = false;
  if (topology.closed()) {
    *source = MassSource::kClosedMesh;
    Integrals in = Integrate(mesh.vertices_m, mesh.triangles, origin);
    if (in.v[0] < 0.0) {
      for (double& x : in.v) x = -x;
      *inverted = true;
      *warning = "winding inverted (normals point inward): signs of volume and inertia corrected";
    }
    if (in.v[0] <= min_volume) {
      return FailedPrecondition("mass properties: closed mesh encloses no volume");
    }
    return SolidFrom(in, origin);
  }
  *source = MassSource::kConvexHull;
  *warning = "mesh is " + topology.Describe() + ": mass properties are those of its convex hull";
  std::vector<Eigen::Vector3d> hull_vertices;
  std::vector<Eigen::Vector3i> hull_triangles;
  ConvexHull(mesh, origin, &hull_vertices, &hull_triangles);
  Integrals in = Integrate(hull_vertices, hull_triangles, origin);
  if (in.v[0] < 0.0) {  // Bullet documents face order, not our convention; be sure.
    for (double& x : in.v) x = -x;
  }
  if (in.v[0] <= min_volume) {
    return FailedPrecondition("mass properties: mesh is " + topology.Describe() +
                              " and flat (its convex hull has no volume)");
  }
  return SolidFrom(in, origin);
}

MassProperties Scaled(const Solid& solid, double density, MassSource source, bool inverted,
                      std::string warning) {
  MassProperties p;
  p.volume_m3 = solid.volume;
  p.mass_kg = density * solid.volume;
  p.com_m = solid.centroid;
  p.inertia_com_kg_m2 = density * solid.inertia_per_density;
  p.source = source;
  p.winding_inverted = inverted;
  p.warning = std::move(warning);
  return p;
}

}  // namespace

Result<MassProperties> ComputeMassProperties(const TriangleMesh& mesh, Density density) {
  if (!std::isfinite(density.kg_per_m3) || density.kg_per_m3 <= 0.0) {
    std::ostringstream s;
    s << "mass properties: density must be finite and positive, got " << density.kg_per_m3
      << " kg/m^3";
    return InvalidArgument(s.str());
  }
  MassSource source;
  bool inverted;
  std::string warning;
  Result<Solid> solid = ComputeSolid(mesh, &source, &inverted, &warning);
  if (!solid.ok()) return solid.status();
  return Scaled(*solid, density.kg_per_m3, source, inverted, std::move(warning));
}

Result<MassProperties> ComputeMassProperties(const TriangleMesh& mesh, Mass mass) {
  if (!std::isfinite(mass.kg) || mass.kg <= 0.0) {
    std::ostringstream s;
    s << "mass properties: mass must be finite and positive, got " << mass.kg << " kg";
    return InvalidArgument(s.str());
  }
  MassSource source;
  bool inverted;
  std::string warning;
  Result<Solid> solid = ComputeSolid(mesh, &source, &inverted, &warning);
  if (!solid.ok()) return solid.status();
  return Scaled(*solid, mass.kg / solid->volume, source, inverted, std::move(warning));
}

PrincipalInertia PrincipalAxes(const Eigen::Matrix3d& inertia_kg_m2) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(inertia_kg_m2);
  PrincipalInertia p;
  p.moments_kg_m2 = eigen.eigenvalues();
  Eigen::Matrix3d R = eigen.eigenvectors();
  // Fix the sign freedom deterministically: the largest component of the
  // first two axes is positive, the third completes a right-handed frame.
  for (int c = 0; c < 2; ++c) {
    Eigen::Index k;
    R.col(c).cwiseAbs().maxCoeff(&k);
    if (R(k, c) < 0.0) R.col(c) = -R.col(c);
  }
  R.col(2) = R.col(0).cross(R.col(1));
  p.R_mesh_principal = R;
  return p;
}

Eigen::Isometry3d PrincipalFrame(const MassProperties& properties) {
  Eigen::Isometry3d T_mesh_body = Eigen::Isometry3d::Identity();
  T_mesh_body.linear() = PrincipalAxes(properties.inertia_com_kg_m2).R_mesh_principal;
  T_mesh_body.translation() = properties.com_m;
  return T_mesh_body;
}

}  // namespace democap::geometry
