// Building an AndOrGraph: the liaisons and precedence checked, feasibility
// memoised over subsets of parts, then the nodes and steps reachable from the
// whole assembly kept (capture framework §II-C).
#include "server/assembly/and_or_graph.h"

#include <algorithm>
#include <functional>
#include <map>
#include <string>
#include <tuple>
#include <utility>

#include "server/assembly/and_or_graph_internal.h"

namespace democap::assembly {
namespace {

using internal::Bit;
using internal::Indices;
using internal::Lowest;
using Mask = internal::Mask;

std::string Quoted(const std::string& s) { return "'" + s + "'"; }

// Parts of `m` reachable from its lowest part through liaisons inside `m`.
Mask ReachableWithin(Mask m, const std::vector<Mask>& adjacency) {
  if (m == 0) return 0;
  Mask seen = Bit(Lowest(m));
  Mask frontier = seen;
  while (frontier != 0) {
    Mask next = 0;
    for (Mask f = frontier; f != 0; f &= f - 1) next |= adjacency[Lowest(f)];
    next &= m & ~seen;
    seen |= next;
    frontier = next;
  }
  return seen;
}

bool Connected(Mask m, const std::vector<Mask>& adjacency) {
  return ReachableWithin(m, adjacency) == m;
}

// A precedence cycle as "'a' only after 'b' only after 'a'", or "" if none.
std::string FindCycle(const std::vector<Liaison>& mates, const std::vector<std::vector<int>>& req) {
  enum { kNew, kOnPath, kDone };
  std::vector<int> state(mates.size(), kNew);
  std::vector<int> path;
  std::string cycle;
  std::function<bool(int)> visit = [&](int m) {
    state[m] = kOnPath;
    path.push_back(m);
    for (const int r : req[m]) {
      if (state[r] == kOnPath) {
        auto from = std::find(path.begin(), path.end(), r);
        for (auto it = from; it != path.end(); ++it)
          cycle += Quoted(mates[*it].name) + " only after ";
        cycle += Quoted(mates[r].name);
        return true;
      }
      if (state[r] == kNew && visit(r)) return true;
    }
    path.pop_back();
    state[m] = kDone;
    return false;
  };
  for (int m = 0; m < static_cast<int>(mates.size()); ++m) {
    if (state[m] == kNew && visit(m)) return cycle;
  }
  return "";
}

}  // namespace

// Builds the graph of one AndOrGraph: memoised feasibility over subsets,
// then the nodes and steps reachable from the whole assembly.
class AndOrGraphBuilder {
 public:
  explicit AndOrGraphBuilder(AndOrGraph* g) : g_(g) {
    adjacency_.assign(g->parts_.size(), 0);
    for (const Mask ends : g->mate_ends_) {
      const int a = Lowest(ends);
      const int b = Lowest(ends & (ends - 1));
      adjacency_[a] |= Bit(b);
      adjacency_[b] |= Bit(a);
    }
    for (int m = 0; m < static_cast<int>(g->requires_.size()); ++m) {
      if (!g->requires_[m].empty()) constrained_.push_back(m);
    }
  }

  const std::vector<Mask>& adjacency() const { return adjacency_; }

  // Validates the inputs, then builds. `parts_field` names the parts in errors.
  static Result<AndOrGraph> Make(const std::vector<std::string>& parts,
                                 const std::vector<Liaison>& mates,
                                 const std::vector<Precedence>& precedence,
                                 const std::string& parts_field) {
    AndOrGraph g;
    if (parts.empty()) return InvalidArgument(parts_field + ": no parts");
    if (parts.size() > static_cast<size_t>(AndOrGraph::kMaxParts)) {
      return InvalidArgument(parts_field + ": " + std::to_string(parts.size()) +
                             " parts, at most " + std::to_string(AndOrGraph::kMaxParts));
    }
    for (size_t i = 0; i < parts.size(); ++i) {
      const std::string field = parts_field + "[" + std::to_string(i) + "]";
      if (parts[i].empty()) return InvalidArgument(field + ": empty part name");
      if (!g.part_index_.emplace(parts[i], static_cast<int>(i)).second) {
        return InvalidArgument(field + ": duplicate part " + Quoted(parts[i]));
      }
      g.parts_.push_back(parts[i]);
    }
    for (size_t i = 0; i < mates.size(); ++i) {
      const Liaison& mate = mates[i];
      const std::string field = "mates[" + std::to_string(i) + "]";
      if (mate.name.empty()) return InvalidArgument(field + ".name: empty mate name");
      if (!g.mate_index_.emplace(mate.name, static_cast<int>(i)).second) {
        return InvalidArgument(field + ".name: duplicate mate " + Quoted(mate.name));
      }
      const auto a = g.part_index_.find(mate.part_a);
      if (a == g.part_index_.end()) {
        return InvalidArgument(field + ".part_a: unknown part " + Quoted(mate.part_a));
      }
      const auto b = g.part_index_.find(mate.part_b);
      if (b == g.part_index_.end()) {
        return InvalidArgument(field + ".part_b: unknown part " + Quoted(mate.part_b));
      }
      if (a->second == b->second) {
        return InvalidArgument(field + ": part_a and part_b are both " + Quoted(mate.part_a));
      }
      g.mates_.push_back(mate);
      g.mate_ends_.push_back(Bit(a->second) | Bit(b->second));
    }
    g.requires_.assign(mates.size(), {});
    for (size_t i = 0; i < precedence.size(); ++i) {
      const std::string field = "precedence[" + std::to_string(i) + "]";
      const auto m = g.mate_index_.find(precedence[i].mate);
      if (m == g.mate_index_.end()) {
        return InvalidArgument(field + ".mate: unknown mate " + Quoted(precedence[i].mate));
      }
      std::vector<int>& req = g.requires_[m->second];
      for (size_t j = 0; j < precedence[i].after.size(); ++j) {
        const auto r = g.mate_index_.find(precedence[i].after[j]);
        if (r == g.mate_index_.end()) {
          return InvalidArgument(field + ".after[" + std::to_string(j) + "]: unknown mate " +
                                 Quoted(precedence[i].after[j]));
        }
        req.push_back(r->second);
      }
    }
    for (std::vector<int>& req : g.requires_) {
      std::sort(req.begin(), req.end());
      req.erase(std::unique(req.begin(), req.end()), req.end());
    }
    if (const std::string cycle = FindCycle(g.mates_, g.requires_); !cycle.empty()) {
      return InvalidArgument("precedence: cycle: " + cycle);
    }

    AndOrGraphBuilder builder(&g);
    const Mask whole = static_cast<Mask>((std::uint64_t{1} << g.parts_.size()) - 1);
    // The parts outside the largest connected component (the first of
    // equal ones) are the unreachable ones.
    Mask reached = 0;
    for (Mask left = whole; left != 0;) {
      const Mask component = ReachableWithin(left, builder.adjacency());
      if (std::popcount(component) > std::popcount(reached)) reached = component;
      left &= ~component;
    }
    if (reached != whole) {
      std::string names;
      for (const int i : Indices(whole & ~reached)) {
        names += (names.empty() ? "" : ", ") + Quoted(g.parts_[i]);
      }
      const bool several = std::popcount(whole & ~reached) > 1;
      return InvalidArgument("mates: part" + std::string(several ? "s " : " ") + names +
                             (several ? " are" : " is") + " not connected to " +
                             Quoted(g.parts_[Lowest(reached)]) + " by any mate");
    }
    DEMOCAP_RETURN_IF_ERROR(builder.Run());
    return g;
  }

  Status Run() {
    const Mask whole = static_cast<Mask>((std::uint64_t{1} << g_->parts_.size()) - 1);
    if (!Feasible(whole)) {
      if (exhausted_) {
        return ResourceExhausted("mates: the And/Or graph needs more than " +
                                 std::to_string(AndOrGraph::kMaxSplitsExamined) +
                                 " candidate splits; too many liaisons for an exhaustive graph");
      }
      return InvalidArgument(
          "precedence: the whole assembly has no feasible step (no assembly order satisfies "
          "the constraints)");
    }
    Collect(whole);
    return Status::Ok();
  }

 private:
  struct RawStep {
    Mask a, b;
  };

  bool Crosses(int mate, Mask s1, Mask s2) const {
    const Mask ends = g_->mate_ends_[mate];
    return (ends & s1) != 0 && (ends & s2) != 0;
  }

  // Every requirement of each mate crossing s1|s2 is internal to s1 or s2.
  bool PrecedenceAllows(Mask s1, Mask s2) const {
    for (const int m : constrained_) {
      if (!Crosses(m, s1, s2)) continue;
      for (const int r : g_->requires_[m]) {
        if (!Internal(r, s1) && !Internal(r, s2)) return false;
      }
    }
    return true;
  }

  // Calls visit(sub) for every connected subset of `within` that holds
  // `root` (a single bit), each once.
  void ConnectedSubsetsWith(Mask root, Mask within, const std::function<bool(Mask)>& visit) {
    Grow(root, adjacency_[Lowest(root)] & within & ~root, 0, within, visit);
  }

  // Reverse search: `extension` are the neighbours of `sub` still allowed;
  // the ones tried already are `forbidden` to later branches.
  bool Grow(Mask sub, Mask extension, Mask forbidden, Mask within,
            const std::function<bool(Mask)>& visit) {
    if (!visit(sub)) return false;
    while (extension != 0) {
      const Mask u = extension & -extension;
      extension &= ~u;
      const Mask grown = sub | u;
      const Mask next = (extension | (adjacency_[Lowest(u)] & within)) & ~grown & ~forbidden;
      if (!Grow(grown, next, forbidden, within, visit)) return false;
      forbidden |= u;
    }
    return true;
  }

  // Internal to `m`: both ends inside.
  bool Internal(int mate, Mask m) const { return (g_->mate_ends_[mate] & ~m) == 0; }

  bool Feasible(Mask s) {
    if (std::popcount(s) == 1) return true;
    if (const auto it = feasible_.find(s); it != feasible_.end()) return it->second;
    std::vector<RawStep> steps;
    const Mask first = Bit(Lowest(s));
    ConnectedSubsetsWith(first, s, [&](Mask s1) {
      if (s1 == s) return true;
      if (++examined_ > AndOrGraph::kMaxSplitsExamined) {
        exhausted_ = true;
        return false;
      }
      const Mask s2 = s & ~s1;
      if (!Connected(s2, adjacency_) || !PrecedenceAllows(s1, s2)) return true;
      if (!Feasible(s1) || exhausted_) return !exhausted_;
      if (!Feasible(s2) || exhausted_) return !exhausted_;
      steps.push_back(RawStep{s1, s2});
      return true;
    });
    if (exhausted_) return false;
    const bool ok = !steps.empty();
    feasible_[s] = ok;
    if (ok) steps_of_[s] = std::move(steps);
    return ok;
  }

  static bool NodeOrder(Mask x, Mask y) {
    if (std::popcount(x) != std::popcount(y)) return std::popcount(x) > std::popcount(y);
    return Indices(x) < Indices(y);
  }

  void Collect(Mask whole) {
    std::set<Mask> reached = {whole};
    std::vector<Mask> stack = {whole};
    while (!stack.empty()) {
      const Mask s = stack.back();
      stack.pop_back();
      const auto it = steps_of_.find(s);
      if (it == steps_of_.end()) continue;
      for (const RawStep& step : it->second) {
        for (const Mask child : {step.a, step.b}) {
          if (reached.insert(child).second) stack.push_back(child);
        }
      }
    }
    std::vector<Mask> masks(reached.begin(), reached.end());
    std::sort(masks.begin(), masks.end(), NodeOrder);
    for (const Mask m : masks) {
      g_->node_by_mask_[m] = static_cast<int>(g_->node_masks_.size());
      g_->node_masks_.push_back(m);
      AndOrGraph::Node node;
      for (const int i : Indices(m)) node.parts.push_back(g_->parts_[i]);
      g_->nodes_.push_back(std::move(node));
    }
    for (const Mask m : masks) {
      const auto it = steps_of_.find(m);
      if (it == steps_of_.end()) continue;
      for (const RawStep& raw : it->second) {
        AndOrGraph::Step step;
        step.result = g_->node_by_mask_.at(m);
        step.child_a = g_->node_by_mask_.at(raw.a);  // raw.a holds m's lowest part
        step.child_b = g_->node_by_mask_.at(raw.b);
        for (int c = 0; c < static_cast<int>(g_->mates_.size()); ++c) {
          if (Crosses(c, raw.a, raw.b)) step.crossing_mates.push_back(g_->mates_[c].name);
        }
        g_->steps_.push_back(std::move(step));
      }
    }
    std::sort(g_->steps_.begin(), g_->steps_.end(),
              [](const AndOrGraph::Step& x, const AndOrGraph::Step& y) {
                return std::tie(x.result, x.child_a, x.child_b) <
                       std::tie(y.result, y.child_a, y.child_b);
              });
    for (int i = 0; i < g_->step_count(); ++i) {
      g_->nodes_[g_->steps_[i].result].steps.push_back(i);
    }
  }

  AndOrGraph* g_;
  std::vector<Mask> adjacency_;
  std::vector<int> constrained_;  // the mates with precedence requirements
  std::unordered_map<Mask, bool> feasible_;
  std::unordered_map<Mask, std::vector<RawStep>> steps_of_;
  std::int64_t examined_ = 0;
  bool exhausted_ = false;
};

Result<AndOrGraph> AndOrGraph::Build(const std::vector<std::string>& parts,
                                     const std::vector<Liaison>& mates,
                                     const std::vector<Precedence>& precedence) {
  return AndOrGraphBuilder::Make(parts, mates, precedence, "parts");
}

Result<AndOrGraph> AndOrGraph::FromSpec(const democap::v1::AssemblySpec& spec) {
  std::map<std::string, bool> class_is_tool;
  for (const democap::v1::PartClassSpec& c : spec.classes()) class_is_tool[c.name()] = c.tool();
  std::vector<std::string> parts;
  std::set<std::string> names, tools;
  for (int i = 0; i < spec.instances_size(); ++i) {
    const democap::v1::PartInstanceSpec& instance = spec.instances(i);
    const std::string field = "instances[" + std::to_string(i) + "]";
    if (instance.name().empty()) return InvalidArgument(field + ".name: empty instance name");
    if (!names.insert(instance.name()).second) {
      return InvalidArgument(field + ".name: duplicate instance " + Quoted(instance.name()));
    }
    const auto c = class_is_tool.find(instance.part_class());
    if (c == class_is_tool.end()) {
      return InvalidArgument(field + ".part_class: unknown class " + Quoted(instance.part_class()));
    }
    if (c->second) {
      tools.insert(instance.name());
    } else {
      parts.push_back(instance.name());
    }
  }
  std::vector<Liaison> mates;
  for (int i = 0; i < spec.mates_size(); ++i) {
    const democap::v1::MateSpec& m = spec.mates(i);
    for (const auto& [field, part] :
         {std::pair{"part_a", m.part_a()}, std::pair{"part_b", m.part_b()}}) {
      if (tools.count(part) != 0) {
        return InvalidArgument("mates[" + std::to_string(i) + "]." + field + ": " + Quoted(part) +
                               " is a tool, not a part");
      }
    }
    mates.push_back(Liaison{m.name(), m.part_a(), m.part_b()});
  }
  std::vector<Precedence> precedence;
  for (const democap::v1::PrecedenceSpec& p : spec.precedence()) {
    precedence.push_back(Precedence{p.mate(), {p.after().begin(), p.after().end()}});
  }
  return AndOrGraphBuilder::Make(parts, mates, precedence, "instances");
}

}  // namespace democap::assembly
