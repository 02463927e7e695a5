// The And/Or graph of an assembly (capture framework §II-C, Fig. 7; DESIGN
// "Assembly order"): every feasible sub-assembly and every AND step that
// joins two of them, derived from the liaisons (mates) and the precedence
// constraints. Also the runtime rules the scene and the guidance use.
//
// An AndOrGraph is immutable once built (part of the assembly model, shared
// by every session): all const methods may be called from any thread.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "democap/v1/assembly_spec.pb.h"
#include "server/common/status.h"

namespace democap::assembly {

// A liaison: mate `name` connects part_a and part_b (instance names).
struct Liaison {
  std::string name;
  std::string part_a;
  std::string part_b;
};

// Mate `mate` may only be made after every mate in `after` (PrecedenceSpec).
struct Precedence {
  std::string mate;
  std::vector<std::string> after;
};

class AndOrGraph {
 public:
  // Subsets are bitmasks of part indices.
  static constexpr int kMaxParts = 24;
  // Candidate splits examined while building; beyond it Build fails with
  // kResourceExhausted (a dense liaison graph has ~3^n/2 steps).
  static constexpr std::int64_t kMaxSplitsExamined = std::int64_t{1} << 21;

  // An OR node: a feasible sub-assembly.
  struct Node {
    std::vector<std::string> parts;  // in parts() order
    std::vector<int> steps;          // the AND steps that make this node; empty for a part alone
  };
  // An AND step (hyperedge): joining child_a and child_b makes `result`.
  struct Step {
    int result = -1;
    int child_a = -1;  // the child holding the result's first part (parts() order)
    int child_b = -1;
    std::vector<std::string> crossing_mates;  // made by this step, in mates() order
  };

  // Nodes are the connected subsets of the liaison graph (parts alone
  // included). An AND step splits a node S into connected, disjoint S1, S2
  // with S1 ∪ S2 = S, at least one liaison crossing them, and every
  // precedence requirement of each crossing mate a mate internal to S1 or S2
  // (made earlier; a mate crossing in the same step does not count). A node
  // is feasible if it is a single part or has a step into feasible children.
  // Only the nodes and steps reachable from the whole assembly are kept.
  //
  // Errors (kInvalidArgument unless noted) name the field: "parts[3]:
  // duplicate part 'wing'", "mates[1].part_b: unknown part 'cockpt'",
  // "mates[2]: part_a and part_b are both 'bolt'", "precedence[0].after[1]:
  // unknown mate 'x'", "precedence: cycle: 'a' only after 'b' only after
  // 'a'", "mates: part 'cockpit' is not connected to 'wing_top' by any
  // mate" (the parts outside the largest connected group), "precedence: the whole assembly has no
  // feasible step" (constraints that no order satisfies), more than kMaxParts parts, and
  // kResourceExhausted past kMaxSplitsExamined. Several Precedence entries
  // for one mate add up.
  static Result<AndOrGraph> Build(const std::vector<std::string>& parts,
                                  const std::vector<Liaison>& mates,
                                  const std::vector<Precedence>& precedence);

  // From a spec: the parts are the instances whose class is not a tool; mates
  // and precedence as in the spec. Errors name the spec's fields
  // ("mates[1].part_b: 'screwdriver' is a tool, not a part").
  static Result<AndOrGraph> FromSpec(const democap::v1::AssemblySpec& spec);

  const std::vector<std::string>& parts() const { return parts_; }
  const std::vector<Liaison>& mates() const { return mates_; }
  // The mates `mate` must come after (merged, in mates() order); empty for an unknown mate.
  std::vector<std::string> RequirementsOf(const std::string& mate) const;

  // Node 0 is the whole assembly; then by decreasing size, equal sizes in
  // lexicographic order of their part indices. Steps are ordered by
  // (result, child_a, child_b).
  int node_count() const { return static_cast<int>(nodes_.size()); }
  const Node& node(int i) const { return nodes_[i]; }
  int step_count() const { return static_cast<int>(steps_.size()); }
  const Step& step(int i) const { return steps_[i]; }
  // The node with exactly these parts, or -1.
  int FindNode(const std::set<std::string>& parts) const;
  // The step joining these two sub-assemblies (either order), or -1.
  int FindStep(const std::set<std::string>& sub_a, const std::set<std::string>& sub_b) const;

  // The runtime rule: true when sub_a and sub_b are non-empty, disjoint sets
  // of known parts, at least one liaison connects a part of one to a part of
  // the other, and every requirement of each such crossing mate is in
  // mates_done. `crossing_mates` (optional) receives the crossing mates in
  // mates() order whether or not precedence allows them (empty: no liaison).
  //
  // A local rule: with a cyclic liaison graph and precedence it can allow a
  // join after which the assembly can no longer be completed (see
  // Completable); on a tree of liaisons that never happens.
  bool CanJoin(const std::set<std::string>& sub_a, const std::set<std::string>& sub_b,
               const std::set<std::string>& mates_done,
               std::vector<std::string>* crossing_mates = nullptr) const;

  // For guidance (§II-D): given the current sub-assemblies (a partition of
  // the parts) and the sub-assembly `grasped` holding the grasped part, the
  // parts of other sub-assemblies at the far end of a crossing mate of a
  // join CanJoin allows: where the arrows point. In parts() order, no
  // duplicates.
  std::vector<std::string> NextPartners(const std::vector<std::set<std::string>>& sub_assemblies,
                                        const std::set<std::string>& grasped,
                                        const std::set<std::string>& mates_done) const;

  // True when the whole assembly can still be reached from these
  // sub-assemblies (a partition of the parts, each made through the graph's
  // steps) by steps of the graph. False for an unknown part or a set that is
  // not a node.
  bool Completable(const std::vector<std::set<std::string>>& sub_assemblies) const;

  // {"parts": [...], "mates": [{"name", "part_a", "part_b", "after": [...]}],
  //  "nodes": [{"id", "parts": [...]}],
  //  "steps": [{"id", "result", "children": [a, b], "mates": [...]}]}
  std::string ToJson() const;
  // Graphviz: a box per node labelled by its parts, each AND step a point
  // joined to its result above and its two children below (as Fig. 7).
  std::string ToDot() const;

 private:
  using Mask = std::uint32_t;

  AndOrGraph() = default;
  // *ok = false when a name is unknown.
  Mask MaskOf(const std::set<std::string>& parts, bool* ok) const;

  std::vector<std::string> parts_;
  std::unordered_map<std::string, int> part_index_;
  std::vector<Liaison> mates_;
  std::unordered_map<std::string, int> mate_index_;
  std::vector<Mask> mate_ends_;             // per mate: its two parts
  std::vector<std::vector<int>> requires_;  // per mate: the mates it comes after
  std::vector<Mask> node_masks_;            // per node
  std::unordered_map<Mask, int> node_by_mask_;
  std::vector<Node> nodes_;
  std::vector<Step> steps_;

  friend class AndOrGraphBuilder;
};

}  // namespace democap::assembly
