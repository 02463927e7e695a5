// The assemblies a server offers: the built-in hands-only scene plus the
// models added by the loader of --catalog DIR (server/scene/assembly_loader.h).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "server/common/status.h"
#include "server/core/scene_simulator.h"

namespace democap::core {

inline constexpr char kHandsOnlyAssembly[] = "hands-only";

class Catalog {
 public:
  Catalog();  // holds hands-only

  // ALREADY_EXISTS when the name is taken. Not thread-safe: fill it before serving.
  Status Add(std::shared_ptr<const AssemblyModel> model);
  // NOT_FOUND naming the assembly and the ones that exist. "" means hands-only.
  Result<std::shared_ptr<const AssemblyModel>> Find(const std::string& name) const;
  std::vector<std::shared_ptr<const AssemblyModel>> All() const;

 private:
  std::map<std::string, std::shared_ptr<const AssemblyModel>> models_;
};

}  // namespace democap::core
