#include "server/core/catalog.h"

#include "server/common/input_text.h"

namespace democap::core {

Catalog::Catalog() {
  auto hands = std::make_shared<AssemblyModel>();
  hands->name = kHandsOnlyAssembly;
  hands->description = "No parts: hands only";
  hands->proto.set_name(hands->name);
  hands->proto.set_description(hands->description);
  models_[hands->name] = hands;
}

Status Catalog::Add(std::shared_ptr<const AssemblyModel> model) {
  if (models_.count(model->name))
    return AlreadyExists("assembly '" + model->name + "' is defined twice");
  models_[model->name] = std::move(model);
  return Status::Ok();
}

Result<std::shared_ptr<const AssemblyModel>> Catalog::Find(const std::string& name) const {
  auto it = models_.find(name.empty() ? kHandsOnlyAssembly : name);
  if (it != models_.end()) return it->second;
  std::string known;
  for (const auto& [n, m] : models_) known += (known.empty() ? "" : ", ") + n;
  return NotFound("assembly " + QuoteInput(name, kMaxNameBytes) +
                  " is not in the catalog (known: " + known + ")");
}

std::vector<std::shared_ptr<const AssemblyModel>> Catalog::All() const {
  std::vector<std::shared_ptr<const AssemblyModel>> out;
  for (const auto& [n, m] : models_) out.push_back(m);
  return out;
}

}  // namespace democap::core
