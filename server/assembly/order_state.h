// The assembly-order state of one session: how the parts are grouped into
// sub-assemblies and which mates are made. The rules come from an
// AndOrGraph (the model, shared and immutable); this is the state, a
// copyable value (not thread-safe) that the scene owns.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "server/assembly/and_or_graph.h"
#include "server/common/status.h"

namespace democap::assembly {

class OrderState {
 public:
  // Every part of `graph` alone, no mate made.
  static OrderState Start(const AndOrGraph& graph);

  // Joins the sub-assemblies of mate's two parts, which `graph`.CanJoin must
  // allow; every crossing mate between them is made (a closing cycle of
  // liaisons makes several at once) and listed in `made` (optional, mates()
  // order). Errors, leaving the state unchanged: kNotFound for an unknown
  // mate, kFailedPrecondition when its parts are already one sub-assembly or
  // precedence forbids the join ("mate 'wt_bu' only after 'bu_bl'").
  Status Join(const AndOrGraph& graph, const std::string& mate,
              std::vector<std::string>* made = nullptr);

  // In the order of their first part in graph.parts().
  const std::vector<std::set<std::string>>& sub_assemblies() const { return sub_assemblies_; }
  const std::set<std::string>& mates_done() const { return mates_done_; }
  // The sub-assembly holding `part`, or nullptr for an unknown part.
  const std::set<std::string>* SubAssemblyOf(const std::string& part) const;
  // Guidance: AndOrGraph::NextPartners for the sub-assembly of `part`.
  std::vector<std::string> NextPartners(const AndOrGraph& graph, const std::string& part) const;
  // One sub-assembly holds every part.
  bool complete() const { return sub_assemblies_.size() == 1; }

  bool operator==(const OrderState&) const = default;

 private:
  std::vector<std::set<std::string>> sub_assemblies_;
  std::set<std::string> mates_done_;
};

}  // namespace democap::assembly
