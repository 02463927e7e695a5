// Mass, centre of mass and inertia of a part from its triangle mesh, assuming
// uniform density.
//
// Closed mesh: exact integrals over the enclosed solid by the divergence
// theorem (one signed tetrahedron per triangle; D. Eberly, "Polyhedral Mass
// Properties (Revisited)", Geometric Tools 2002, after B. Mirtich, "Fast and
// Accurate Computation of Polyhedral Mass Properties", JGT 1996).
//
// Open mesh (a boundary, inconsistently wound or non-manifold edge; see
// AnalyzeTopology): the enclosed solid is undefined, and the divergence sum of
// an open surface depends on where the origin is, so it is not used. We
// integrate the solid convex hull of the vertices instead (Bullet's
// btConvexHullComputer, Preparata–Hong), flag `source = kConvexHull` and say so
// in `warning`. The hull is exact for convex parts that are merely
// unwelded/holed and an upper bound on volume otherwise; a density then
// overestimates mass, a given mass spreads it too far out.
//
// Closed mesh with negative signed volume (wound inward): every integral
// changes sign together, so the magnitudes are exact; they are negated, and
// `winding_inverted` is set with a warning.
//
// Pure functions of their arguments; callable from any thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "server/common/status.h"
#include "server/geometry/mesh.h"

namespace democap::geometry {

// Strong types so that a density is never passed as a mass.
struct Density {
  double kg_per_m3;
};
struct Mass {
  double kg;
};

enum class MassSource {
  kClosedMesh,  // the mesh's own enclosed solid
  kConvexHull,  // the mesh was open; its convex hull was integrated
};

struct MassProperties {
  double mass_kg = 0.0;
  double volume_m3 = 0.0;                           // of the integrated solid, > 0
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();  // centre of mass, mesh frame
  // Inertia tensor about com_m in mesh axes: ∫ (|r|² I − r rᵀ) dm, r from com_m.
  // Symmetric positive definite; off-diagonals are the negated products.
  Eigen::Matrix3d inertia_com_kg_m2 = Eigen::Matrix3d::Zero();
  MassSource source = MassSource::kClosedMesh;
  bool winding_inverted = false;
  std::string warning;  // empty iff source == kClosedMesh and !winding_inverted
};

// Fails (InvalidArgument) for a density or mass that is not finite and
// positive or a mesh ValidateMesh rejects, and (FailedPrecondition) when the
// integrated solid has no volume, e.g. an open flat sheet.
Result<MassProperties> ComputeMassProperties(const TriangleMesh& mesh, Density density);
Result<MassProperties> ComputeMassProperties(const TriangleMesh& mesh, Mass mass);

// Principal moments (ascending) and the rotation whose columns are the
// principal axes in mesh coordinates: inertia = R · diag(moments) · Rᵀ,
// det R = +1. What Bullet needs (btRigidBody takes a diagonal inertia).
struct PrincipalInertia {
  Eigen::Vector3d moments_kg_m2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_mesh_principal = Eigen::Matrix3d::Identity();
};
PrincipalInertia PrincipalAxes(const Eigen::Matrix3d& inertia_kg_m2);

// T_mesh_body: the principal body frame (origin at com_m, axes
// R_mesh_principal) in mesh coordinates. A Bullet body is simulated in this
// frame with local inertia PrincipalAxes(...).moments_kg_m2; pass
// T_mesh_body.inverse() to MakeCompoundShape to place the collider in it.
Eigen::Isometry3d PrincipalFrame(const MassProperties& properties);

}  // namespace democap::geometry
