#include "server/assembly/order_state.h"

#include <algorithm>

namespace democap::assembly {
namespace {

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out;
}

}  // namespace

OrderState OrderState::Start(const AndOrGraph& graph) {
  OrderState state;
  for (const std::string& p : graph.parts()) state.sub_assemblies_.push_back({p});
  return state;
}

const std::set<std::string>* OrderState::SubAssemblyOf(const std::string& part) const {
  for (const std::set<std::string>& sub : sub_assemblies_) {
    if (sub.count(part) != 0) return &sub;
  }
  return nullptr;
}

Status OrderState::Join(const AndOrGraph& graph, const std::string& mate,
                        std::vector<std::string>* made) {
  if (made != nullptr) made->clear();
  const auto it = std::find_if(graph.mates().begin(), graph.mates().end(),
                               [&](const Liaison& l) { return l.name == mate; });
  if (it == graph.mates().end()) return NotFound("mate '" + mate + "': unknown mate");
  const std::set<std::string>* a = SubAssemblyOf(it->part_a);
  const std::set<std::string>* b = SubAssemblyOf(it->part_b);
  if (a == nullptr || b == nullptr) {
    return FailedPrecondition("mate '" + mate + "': this state is not of the graph's parts");
  }
  if (a == b) {
    return FailedPrecondition("mate '" + mate + "': '" + it->part_a + "' and '" + it->part_b +
                              "' are already one sub-assembly");
  }
  std::vector<std::string> crossing;
  if (!graph.CanJoin(*a, *b, mates_done_, &crossing)) {
    std::vector<std::string> missing;
    for (const std::string& c : crossing) {
      for (const std::string& r : graph.RequirementsOf(c)) {
        if (mates_done_.count(r) == 0 &&
            std::find(missing.begin(), missing.end(), r) == missing.end()) {
          missing.push_back(r);
        }
      }
    }
    return FailedPrecondition("mate '" + mate + "' only after " + JoinNames(missing));
  }
  const auto ia = a - sub_assemblies_.data();
  const auto ib = b - sub_assemblies_.data();
  const auto keep = std::min(ia, ib);
  const auto drop = std::max(ia, ib);
  sub_assemblies_[keep].insert(sub_assemblies_[drop].begin(), sub_assemblies_[drop].end());
  sub_assemblies_.erase(sub_assemblies_.begin() + drop);
  mates_done_.insert(crossing.begin(), crossing.end());
  if (made != nullptr) *made = std::move(crossing);
  return Status::Ok();
}

std::vector<std::string> OrderState::NextPartners(const AndOrGraph& graph,
                                                  const std::string& part) const {
  const std::set<std::string>* grasped = SubAssemblyOf(part);
  if (grasped == nullptr) return {};
  return graph.NextPartners(sub_assemblies_, *grasped, mates_done_);
}

}  // namespace democap::assembly
