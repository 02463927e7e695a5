// The part meshes of the demo assemblies (server/catalog/airplane and
// server/catalog/cassette), generated rather than drawn so that every number
// in the specs can be traced to the code below; docs/catalog.md lists the
// dimensions. The generated OBJ files are committed beside the specs and a
// test (tests/catalog) regenerates them and compares bytes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "server/common/status.h"
#include "server/geometry/mesh.h"

namespace democap::catalog {

struct CatalogMesh {
  std::string path;                // relative to the catalog folder, e.g. "airplane/bolt.obj"
  std::string comment;             // one line for the file's header: what the part is
  geometry::TriangleMesh mesh_mm;  // part frame, millimetres, closed, outward-wound
};

// Every generated mesh, in a fixed order. Deterministic: the same values on
// every call.
std::vector<CatalogMesh> CatalogMeshes();

// The OBJ text of one mesh: a header comment, "v x y z" with 4 decimals
// (millimetres) and "f a b c" (1-based, counter-clockwise seen from outside).
std::string ToObj(const CatalogMesh& mesh);

// Writes every mesh under `catalog_dir` (creating airplane/ and cassette/ when
// missing), overwriting existing files. IoError naming the file when one
// cannot be written.
Status WriteCatalogMeshes(const std::filesystem::path& catalog_dir);

}  // namespace democap::catalog
