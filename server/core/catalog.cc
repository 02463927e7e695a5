#include "server/core/catalog.h"

#include <filesystem>

namespace democap::core {

Result<std::unique_ptr<Catalog>> Catalog::Load(const std::string& dir) {
  auto catalog = std::make_unique<Catalog>();
  auto hands = std::make_shared<AssemblyModel>();
  hands->name = kHandsOnlyAssembly;
  hands->description = "No parts: hands only";
  hands->proto.set_name(hands->name);
  hands->proto.set_description(hands->description);
  catalog->models_[hands->name] = hands;
  if (!dir.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
      return NotFound("catalog folder '" + dir + "' does not exist or is not a folder");
  }
  return catalog;
}

Result<std::shared_ptr<const AssemblyModel>> Catalog::Find(const std::string& name) const {
  auto it = models_.find(name.empty() ? kHandsOnlyAssembly : name);
  if (it != models_.end()) return it->second;
  std::string known;
  for (const auto& [n, m] : models_) known += (known.empty() ? "" : ", ") + n;
  return NotFound("assembly '" + name + "' is not in the catalog (known: " + known + ")");
}

std::vector<std::shared_ptr<const AssemblyModel>> Catalog::All() const {
  std::vector<std::shared_ptr<const AssemblyModel>> out;
  for (const auto& [n, m] : models_) out.push_back(m);
  return out;
}

}  // namespace democap::core
