// Loading assemblies: one folder (assembly.textproto and its meshes) into a
// PhysicsAssemblyModel, and a catalog folder of such folders into the
// server's core::Catalog (docs/catalog.md).
#pragma once

#include <memory>
#include <string>

#include "democap/v1/assembly_spec.pb.h"
#include "server/common/status.h"
#include "server/core/catalog.h"
#include "server/geometry/point_collider_cache.h"
#include "server/scene/assembly_model.h"

namespace democap::scene {

// Reads `folder`/assembly.textproto and its meshes. Errors name the file, the
// field and the cause (e.g. "cube/assembly.textproto: instances[0].part_class:
// unknown class 'cub'"). Meshes are files relative to the folder, or the
// primitives "box:HX,HY,HZ" and "cylinder:R,HALF_HEIGHT" (metres).
Result<std::shared_ptr<PhysicsAssemblyModel>> LoadAssemblyFolder(
    const std::string& folder, std::shared_ptr<geometry::PointColliderCache> cache);

// From a spec already in memory; mesh files are looked up relative to `folder`.
Result<std::shared_ptr<PhysicsAssemblyModel>> BuildAssemblyModel(
    const democap::v1::AssemblySpec& spec, const std::string& folder, const std::string& spec_name,
    std::shared_ptr<geometry::PointColliderCache> cache);

// Every sub-folder of `dir` holding an assembly.textproto, added to a new
// catalog beside hands-only. An empty `dir`: hands-only alone.
Result<std::unique_ptr<core::Catalog>> LoadCatalog(const std::string& dir);

}  // namespace democap::scene
