// The assemblies a server offers: the built-in hands-only scene plus the
// assembly folders of --catalog DIR.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "server/common/status.h"
#include "server/core/scene.h"

namespace democap::core {

inline constexpr char kHandsOnlyAssembly[] = "hands-only";

class Catalog {
 public:
  // Loads every assembly folder under `dir` (empty: none). Errors name the folder.
  static Result<std::unique_ptr<Catalog>> Load(const std::string& dir);

  // NOT_FOUND naming the assembly and the ones that exist. "" means hands-only.
  Result<std::shared_ptr<const AssemblyModel>> Find(const std::string& name) const;
  std::vector<std::shared_ptr<const AssemblyModel>> All() const;

 private:
  std::map<std::string, std::shared_ptr<const AssemblyModel>> models_;
};

}  // namespace democap::core
