// The AndOrGraph's queries and the runtime rules the scene and the guidance
// use (CanJoin, NextPartners, Completable).
#include "server/assembly/and_or_graph.h"

#include <algorithm>
#include <string>

#include "server/assembly/and_or_graph_internal.h"

namespace democap::assembly {

using internal::Bit;
using internal::Indices;

std::vector<std::string> AndOrGraph::RequirementsOf(const std::string& mate) const {
  std::vector<std::string> out;
  const auto it = mate_index_.find(mate);
  if (it == mate_index_.end()) return out;
  for (const int r : requires_[it->second]) out.push_back(mates_[r].name);
  return out;
}

AndOrGraph::Mask AndOrGraph::MaskOf(const std::set<std::string>& parts, bool* ok) const {
  Mask m = 0;
  *ok = true;
  for (const std::string& p : parts) {
    const auto it = part_index_.find(p);
    if (it == part_index_.end()) {
      *ok = false;
      return 0;
    }
    m |= Bit(it->second);
  }
  return m;
}

int AndOrGraph::FindNode(const std::set<std::string>& parts) const {
  bool ok = false;
  const Mask m = MaskOf(parts, &ok);
  if (!ok) return -1;
  const auto it = node_by_mask_.find(m);
  return it == node_by_mask_.end() ? -1 : it->second;
}

int AndOrGraph::FindStep(const std::set<std::string>& sub_a,
                         const std::set<std::string>& sub_b) const {
  const int a = FindNode(sub_a);
  const int b = FindNode(sub_b);
  if (a < 0 || b < 0) return -1;
  const Mask both = node_masks_[a] | node_masks_[b];
  if ((node_masks_[a] & node_masks_[b]) != 0) return -1;
  const auto it = node_by_mask_.find(both);
  if (it == node_by_mask_.end()) return -1;
  for (const int s : nodes_[it->second].steps) {
    if ((steps_[s].child_a == a && steps_[s].child_b == b) ||
        (steps_[s].child_a == b && steps_[s].child_b == a)) {
      return s;
    }
  }
  return -1;
}

bool AndOrGraph::CanJoin(const std::set<std::string>& sub_a, const std::set<std::string>& sub_b,
                         const std::set<std::string>& mates_done,
                         std::vector<std::string>* crossing_mates) const {
  if (crossing_mates != nullptr) crossing_mates->clear();
  bool ok_a = false, ok_b = false;
  const Mask a = MaskOf(sub_a, &ok_a);
  const Mask b = MaskOf(sub_b, &ok_b);
  if (!ok_a || !ok_b || a == 0 || b == 0 || (a & b) != 0) return false;
  bool any = false;
  bool allowed = true;
  for (int m = 0; m < static_cast<int>(mates_.size()); ++m) {
    const Mask ends = mate_ends_[m];
    if ((ends & a) == 0 || (ends & b) == 0) continue;
    any = true;
    if (crossing_mates != nullptr) crossing_mates->push_back(mates_[m].name);
    for (const int r : requires_[m]) {
      if (mates_done.count(mates_[r].name) == 0) allowed = false;
    }
  }
  return any && allowed;
}

std::vector<std::string> AndOrGraph::NextPartners(
    const std::vector<std::set<std::string>>& sub_assemblies, const std::set<std::string>& grasped,
    const std::set<std::string>& mates_done) const {
  bool ok = false;
  const Mask g = MaskOf(grasped, &ok);
  if (!ok || g == 0) return {};
  Mask partners = 0;
  std::vector<std::string> crossing;
  for (const std::set<std::string>& other : sub_assemblies) {
    bool other_ok = false;
    const Mask o = MaskOf(other, &other_ok);
    if (!other_ok || (o & g) != 0) continue;
    if (!CanJoin(grasped, other, mates_done, &crossing)) continue;
    for (const std::string& name : crossing) partners |= mate_ends_[mate_index_.at(name)] & o;
  }
  std::vector<std::string> out;
  for (const int i : Indices(partners)) out.push_back(parts_[i]);
  return out;
}

bool AndOrGraph::Completable(const std::vector<std::set<std::string>>& sub_assemblies) const {
  // A node can be made from the current sub-assemblies when it is one of
  // them or has a step whose children both can; nodes are in decreasing
  // size, so children are decided first when walking backwards.
  std::vector<char> made(nodes_.size(), 0);
  Mask covered = 0;
  for (const std::set<std::string>& sub : sub_assemblies) {
    const int n = FindNode(sub);
    if (n < 0 || (node_masks_[n] & covered) != 0) return false;
    covered |= node_masks_[n];
    made[n] = 1;
  }
  if (covered != node_masks_[0]) return false;
  for (int n = node_count() - 1; n >= 0; --n) {
    for (const int s : nodes_[n].steps) {
      if (made[steps_[s].child_a] && made[steps_[s].child_b]) made[n] = 1;
    }
  }
  return made[0] != 0;
}

}  // namespace democap::assembly
