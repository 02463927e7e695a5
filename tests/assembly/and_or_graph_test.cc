#include "server/assembly/and_or_graph.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <set>
#include <string>
#include <vector>

namespace democap::assembly {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using Parts = std::set<std::string>;

// The airplane's four components in Fig. 7's order (cockpit, wing top, body
// upper, body lower) and the tree of Fig. 8: BL – BU – WT – C.
const std::vector<std::string> kAirplane = {"cockpit", "wing_top", "body_upper", "body_lower"};
const std::vector<Liaison> kAirplaneMates = {
    {"bu_bl", "body_upper", "body_lower"},
    {"bu_wt", "body_upper", "wing_top"},
    {"wt_c", "wing_top", "cockpit"},
};

AndOrGraph Airplane(const std::vector<Precedence>& precedence = {}) {
  Result<AndOrGraph> g = AndOrGraph::Build(kAirplane, kAirplaneMates, precedence);
  EXPECT_TRUE(g.ok()) << g.status().ToString();
  return std::move(g).value();
}

Parts PartsOf(const AndOrGraph& g, int node) {
  return Parts(g.node(node).parts.begin(), g.node(node).parts.end());
}

// Every step joins two disjoint nodes into its result, by the mates between them.
void ExpectStepsConsistent(const AndOrGraph& g) {
  for (int i = 0; i < g.step_count(); ++i) {
    const AndOrGraph::Step& s = g.step(i);
    Parts a = PartsOf(g, s.child_a), b = PartsOf(g, s.child_b), both = a;
    both.insert(b.begin(), b.end());
    EXPECT_EQ(both.size(), a.size() + b.size()) << "step " << i;
    EXPECT_EQ(both, PartsOf(g, s.result)) << "step " << i;
    EXPECT_FALSE(s.crossing_mates.empty()) << "step " << i;
    for (const std::string& m : s.crossing_mates) {
      const auto l = std::find_if(g.mates().begin(), g.mates().end(),
                                  [&](const Liaison& x) { return x.name == m; });
      ASSERT_NE(l, g.mates().end());
      EXPECT_TRUE((a.count(l->part_a) && b.count(l->part_b)) ||
                  (b.count(l->part_a) && a.count(l->part_b)))
          << "step " << i << " mate " << m;
    }
    EXPECT_EQ(g.FindStep(a, b), i);
    EXPECT_EQ(g.FindStep(b, a), i);
  }
}

TEST(AndOrGraph, AirplaneHasTenSteps) {
  const AndOrGraph g = Airplane();
  EXPECT_EQ(g.step_count(), 10);  // Fig. 7
  EXPECT_EQ(g.node_count(), 10);  // 4 parts, 3 pairs, 2 triples, the whole
  EXPECT_EQ(PartsOf(g, 0), Parts(kAirplane.begin(), kAirplane.end()));
  EXPECT_EQ(g.node(0).steps.size(), 3u);  // cut any one of the three liaisons
  ExpectStepsConsistent(g);
  for (int i = 0; i < g.step_count(); ++i) EXPECT_EQ(g.step(i).crossing_mates.size(), 1u);
  // Not connected, so no sub-assembly: cockpit with body upper.
  EXPECT_EQ(g.FindNode({"cockpit", "body_upper"}), -1);
  EXPECT_EQ(g.FindNode({"cockpit", "wing_top", "body_upper"}), 1);
}

// §II-C's walk-through: at first only BU–BL, BU–WT and WT–C may join; after
// step 8 (C + WT) the pair may join BU (step 5), although C alone may not.
TEST(AndOrGraph, AirplaneRuntimeJoins) {
  const AndOrGraph g = Airplane();
  std::vector<std::string> crossing;
  EXPECT_FALSE(g.CanJoin({"cockpit"}, {"body_upper"}, {}, &crossing));
  EXPECT_THAT(crossing, IsEmpty());
  EXPECT_TRUE(g.CanJoin({"cockpit", "wing_top"}, {"body_upper"}, {"wt_c"}, &crossing));
  EXPECT_THAT(crossing, ElementsAre("bu_wt"));
  EXPECT_GE(g.FindStep({"cockpit", "wing_top"}, {"body_upper"}), 0);

  int allowed = 0;
  for (size_t i = 0; i < kAirplane.size(); ++i) {
    for (size_t j = i + 1; j < kAirplane.size(); ++j) {
      allowed += g.CanJoin({kAirplane[i]}, {kAirplane[j]}, {}) ? 1 : 0;
    }
  }
  EXPECT_EQ(allowed, 3);
  EXPECT_TRUE(g.CanJoin({"body_upper"}, {"body_lower"}, {}));
  EXPECT_TRUE(g.CanJoin({"wing_top"}, {"body_upper"}, {}));
  EXPECT_TRUE(g.CanJoin({"cockpit"}, {"wing_top"}, {}));
  EXPECT_TRUE(g.CanJoin({"cockpit", "wing_top", "body_upper"}, {"body_lower"}, {}));
}

TEST(AndOrGraph, CanJoinRejectsMalformedSets) {
  const AndOrGraph g = Airplane();
  EXPECT_FALSE(g.CanJoin({}, {"wing_top"}, {}));
  EXPECT_FALSE(g.CanJoin({"cockpit"}, {"wingtop"}, {}));               // unknown part
  EXPECT_FALSE(g.CanJoin({"cockpit", "wing_top"}, {"wing_top"}, {}));  // overlap
  EXPECT_FALSE(g.CanJoin({"cockpit"}, {"cockpit"}, {}));
}

TEST(AndOrGraph, NextPartnersForGuidance) {
  const AndOrGraph g = Airplane();
  const std::vector<Parts> alone = {{"cockpit"}, {"wing_top"}, {"body_upper"}, {"body_lower"}};
  EXPECT_THAT(g.NextPartners(alone, {"body_upper"}, {}), ElementsAre("wing_top", "body_lower"));
  EXPECT_THAT(g.NextPartners(alone, {"cockpit"}, {}), ElementsAre("wing_top"));
  const std::vector<Parts> after_c_wt = {{"cockpit", "wing_top"}, {"body_upper"}, {"body_lower"}};
  // The arrow points at the mate's part (wing top), not at the whole pair.
  EXPECT_THAT(g.NextPartners(after_c_wt, {"body_upper"}, {"wt_c"}),
              ElementsAre("wing_top", "body_lower"));
  EXPECT_THAT(g.NextPartners(after_c_wt, {"cockpit", "wing_top"}, {"wt_c"}),
              ElementsAre("body_upper"));
  EXPECT_THAT(g.NextPartners(after_c_wt, {"body_lower"}, {"wt_c"}), ElementsAre("body_upper"));
  EXPECT_THAT(g.NextPartners(after_c_wt, {"unknown"}, {"wt_c"}), IsEmpty());
}

// A star: the centre with three leaves. Nodes: 4 parts, the centre with 1, 2
// or 3 leaves (3 + 3 + 1). A node with k leaves splits only by taking one
// leaf off (leaves do not touch each other): 3·1 + 3·2 + 3 = 12 steps.
TEST(AndOrGraph, StarOfFour) {
  const Result<AndOrGraph> g = AndOrGraph::Build(
      {"hub", "a", "b", "c"}, {{"ha", "hub", "a"}, {"hb", "hub", "b"}, {"hc", "hub", "c"}}, {});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->node_count(), 11);
  EXPECT_EQ(g->step_count(), 12);
  ExpectStepsConsistent(*g);
  EXPECT_FALSE(g->CanJoin({"a"}, {"b"}, {}));
  EXPECT_TRUE(g->CanJoin({"a", "hub"}, {"b"}, {"ha"}));
}

// A ring a–b–c–d–a. Nodes: 4 parts, 4 arcs of 2, 4 arcs of 3, the whole.
// Steps: the whole into two arcs (1+3: 4 ways, 2+2: 2 ways) crossing two
// liaisons each, each 3-arc 2 ways, each pair 1: 6 + 8 + 4 = 18.
TEST(AndOrGraph, CycleOfFour) {
  const Result<AndOrGraph> g = AndOrGraph::Build(
      {"a", "b", "c", "d"},
      {{"ab", "a", "b"}, {"bc", "b", "c"}, {"cd", "c", "d"}, {"da", "d", "a"}}, {});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->node_count(), 13);
  EXPECT_EQ(g->step_count(), 18);
  ExpectStepsConsistent(*g);
  EXPECT_EQ(g->node(0).steps.size(), 6u);
  for (const int s : g->node(0).steps) EXPECT_EQ(g->step(s).crossing_mates.size(), 2u);
  std::vector<std::string> crossing;
  EXPECT_TRUE(g->CanJoin({"a", "b", "c"}, {"d"}, {"ab", "bc"}, &crossing));
  EXPECT_THAT(crossing, ElementsAre("cd", "da"));
}

// "bu_wt only after bu_bl". By hand: {BU, WT} cannot be made (BL is not in
// it), so neither can {BU, WT, C}. Left: whole = {BL,BU}+{WT,C} and
// {BL,BU,WT}+{C}; {BL,BU,WT} = {BL,BU}+{WT}; {BL,BU}, {WT,C}: one each.
// 5 steps, 8 nodes (the 4 parts, {BL,BU}, {WT,C}, {BL,BU,WT}, the whole).
TEST(AndOrGraph, PrecedenceRemovesSteps) {
  const AndOrGraph g = Airplane({{"bu_wt", {"bu_bl"}}});
  EXPECT_EQ(g.step_count(), 5);
  EXPECT_EQ(g.node_count(), 8);
  ExpectStepsConsistent(g);
  EXPECT_EQ(g.FindNode({"body_upper", "wing_top"}), -1);
  EXPECT_EQ(g.FindNode({"cockpit", "wing_top", "body_upper"}), -1);
  EXPECT_GE(g.FindNode({"body_lower", "body_upper", "wing_top"}), 0);
  EXPECT_THAT(g.RequirementsOf("bu_wt"), ElementsAre("bu_bl"));
  EXPECT_THAT(g.RequirementsOf("bu_bl"), IsEmpty());

  std::vector<std::string> crossing;
  EXPECT_FALSE(g.CanJoin({"body_upper"}, {"wing_top"}, {}, &crossing));
  EXPECT_THAT(crossing, ElementsAre("bu_wt"));  // the liaison is there; precedence forbids
  EXPECT_TRUE(g.CanJoin({"body_upper", "body_lower"}, {"wing_top"}, {"bu_bl"}));
  EXPECT_FALSE(g.CanJoin({"cockpit", "wing_top"}, {"body_upper"}, {"wt_c"}));

  const std::vector<Parts> alone = {{"cockpit"}, {"wing_top"}, {"body_upper"}, {"body_lower"}};
  EXPECT_THAT(g.NextPartners(alone, {"body_upper"}, {}), ElementsAre("body_lower"));
}

TEST(AndOrGraph, PrecedenceEntriesAddUp) {
  const AndOrGraph g = Airplane({{"bu_wt", {"bu_bl"}}, {"bu_wt", {"wt_c", "bu_bl"}}});
  EXPECT_THAT(g.RequirementsOf("bu_wt"), ElementsAre("bu_bl", "wt_c"));
  // Only {BL,BU} + {WT,C} is left for the whole; the pairs under it: 3 steps.
  EXPECT_EQ(g.step_count(), 3);
}

TEST(AndOrGraph, PrecedenceCycleIsAnError) {
  const Result<AndOrGraph> g = AndOrGraph::Build(
      kAirplane, kAirplaneMates, {{"bu_wt", {"wt_c"}}, {"wt_c", {"bu_bl"}}, {"bu_bl", {"bu_wt"}}});
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().code(), Code::kInvalidArgument);
  EXPECT_THAT(g.status().message(), HasSubstr("precedence: cycle: "));
  EXPECT_THAT(g.status().message(), HasSubstr("'bu_wt' only after 'wt_c'"));
  EXPECT_THAT(g.status().message(), HasSubstr("'bu_bl' only after 'bu_wt'"));

  const Result<AndOrGraph> self =
      AndOrGraph::Build(kAirplane, kAirplaneMates, {{"wt_c", {"wt_c"}}});
  ASSERT_FALSE(self.ok());
  EXPECT_THAT(self.status().message(), HasSubstr("cycle: 'wt_c' only after 'wt_c'"));
}

TEST(AndOrGraph, UnreachablePartIsNamed) {
  const Result<AndOrGraph> g =
      AndOrGraph::Build(kAirplane, {kAirplaneMates[0], kAirplaneMates[1]}, {});
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().message(),
            "mates: part 'cockpit' is not connected to 'wing_top' by any mate");
}

TEST(AndOrGraph, UnreachablePartsAreNamed) {
  const Result<AndOrGraph> g = AndOrGraph::Build({"a", "b", "c", "d"}, {{"ab", "a", "b"}}, {});
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().message(), "mates: parts 'c', 'd' are not connected to 'a' by any mate");
}

TEST(AndOrGraph, BadInputsNameTheField) {
  struct Case {
    std::vector<std::string> parts;
    std::vector<Liaison> mates;
    std::vector<Precedence> precedence;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{}, {}, {}, "parts: no parts"},
      {{"a", "a"}, {}, {}, "parts[1]: duplicate part 'a'"},
      {{"a", ""}, {}, {}, "parts[1]: empty part name"},
      {{"a", "b"}, {{"ab", "a", "x"}}, {}, "mates[0].part_b: unknown part 'x'"},
      {{"a", "b"}, {{"ab", "y", "b"}}, {}, "mates[0].part_a: unknown part 'y'"},
      {{"a", "b"}, {{"ab", "a", "a"}}, {}, "mates[0]: part_a and part_b are both 'a'"},
      {{"a", "b"}, {{"ab", "a", "b"}, {"ab", "b", "a"}}, {}, "mates[1].name: duplicate mate 'ab'"},
      {{"a", "b"}, {{"", "a", "b"}}, {}, "mates[0].name: empty mate name"},
      {{"a", "b"}, {{"ab", "a", "b"}}, {{"ba", {}}}, "precedence[0].mate: unknown mate 'ba'"},
      {{"a", "b"},
       {{"ab", "a", "b"}},
       {{"ab", {}}, {"ab", {"ab", "zz"}}},
       "precedence[1].after[1]: unknown mate 'zz'"},
  };
  for (const Case& c : cases) {
    const Result<AndOrGraph> g = AndOrGraph::Build(c.parts, c.mates, c.precedence);
    ASSERT_FALSE(g.ok()) << c.message;
    EXPECT_EQ(g.status().code(), Code::kInvalidArgument);
    EXPECT_EQ(g.status().message(), c.message);
  }
}

// Two liaisons between the same pair, one after the other: they always
// cross together, so no order exists.
TEST(AndOrGraph, InfeasibleConstraintsAreAnError) {
  const Result<AndOrGraph> g = AndOrGraph::Build(
      {"a", "b"}, {{"first", "a", "b"}, {"second", "a", "b"}}, {{"second", {"first"}}});
  ASSERT_FALSE(g.ok());
  EXPECT_THAT(g.status().message(),
              HasSubstr("precedence: the whole assembly has no feasible step"));
}

TEST(AndOrGraph, SinglePartHasNoSteps) {
  const Result<AndOrGraph> g = AndOrGraph::Build({"only"}, {}, {});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->node_count(), 1);
  EXPECT_EQ(g->step_count(), 0);
  EXPECT_TRUE(g->Completable({{"only"}}));
}

std::vector<std::string> Names(int n) {
  std::vector<std::string> out;
  for (int i = 0; i < n; ++i) out.push_back("p" + std::to_string(i));
  return out;
}

std::vector<Liaison> Chain(const std::vector<std::string>& parts) {
  std::vector<Liaison> out;
  for (size_t i = 1; i < parts.size(); ++i) {
    out.push_back({parts[i - 1] + "-" + parts[i], parts[i - 1], parts[i]});
  }
  return out;
}

// A chain of n parts has C(n+1, 3) steps (4 parts: 10); 24 parts is the limit.
TEST(AndOrGraph, ChainOfTwentyFourAndNoMore) {
  const std::vector<std::string> parts = Names(AndOrGraph::kMaxParts);
  const Result<AndOrGraph> g = AndOrGraph::Build(parts, Chain(parts), {});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->step_count(), 25 * 24 * 23 / 6);
  EXPECT_EQ(g->node_count(), 24 * 25 / 2);

  const std::vector<std::string> more = Names(AndOrGraph::kMaxParts + 1);
  const Result<AndOrGraph> too_many = AndOrGraph::Build(more, Chain(more), {});
  ASSERT_FALSE(too_many.ok());
  EXPECT_EQ(too_many.status().message(), "parts: 25 parts, at most 24");
}

// Every pair of 16 parts touching: ~3^16/2 steps, refused instead of built.
TEST(AndOrGraph, DenseGraphIsRefused) {
  const std::vector<std::string> parts = Names(16);
  std::vector<Liaison> mates;
  for (size_t i = 0; i < parts.size(); ++i) {
    for (size_t j = i + 1; j < parts.size(); ++j) {
      mates.push_back({parts[i] + "-" + parts[j], parts[i], parts[j]});
    }
  }
  const Result<AndOrGraph> g = AndOrGraph::Build(parts, mates, {});
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().code(), Code::kResourceExhausted);
}

// A triangle a, b, c where bc only after ca. Joining a and b is allowed
// locally, but then bc and ca would cross together: a dead end, which the
// graph (no node {a, b}) and Completable see and CanJoin does not.
TEST(AndOrGraph, DeadEndOnACycleWithPrecedence) {
  const Result<AndOrGraph> g = AndOrGraph::Build(
      {"a", "b", "c"}, {{"ab", "a", "b"}, {"bc", "b", "c"}, {"ca", "c", "a"}}, {{"bc", {"ca"}}});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  // Whole = {a, c} + {b} (bc after ca, made in {a, c}); {a, c} = {a} + {c}.
  EXPECT_EQ(g->step_count(), 2);
  EXPECT_TRUE(g->CanJoin({"a"}, {"b"}, {}));
  EXPECT_EQ(g->FindStep({"a"}, {"b"}), -1);
  EXPECT_FALSE(g->Completable({{"a", "b"}, {"c"}}));
  EXPECT_TRUE(g->Completable({{"a"}, {"b"}, {"c"}}));
  EXPECT_TRUE(g->Completable({{"a", "c"}, {"b"}}));
  EXPECT_TRUE(g->Completable({{"a", "b", "c"}}));
  EXPECT_FALSE(g->Completable({{"a"}, {"c"}}));              // not a partition
  EXPECT_FALSE(g->Completable({{"a"}, {"a", "b"}, {"c"}}));  // overlapping
}

TEST(AndOrGraph, DeterministicAndOrderIndependentNodes) {
  const AndOrGraph g1 = Airplane({{"bu_wt", {"bu_bl"}}});
  const AndOrGraph g2 = Airplane({{"bu_wt", {"bu_bl"}}});
  EXPECT_EQ(g1.ToJson(), g2.ToJson());
  EXPECT_EQ(g1.ToDot(), g2.ToDot());
  // Mates listed in another order: the same sub-assemblies.
  const Result<AndOrGraph> g3 = AndOrGraph::Build(
      kAirplane, {kAirplaneMates[2], kAirplaneMates[0], kAirplaneMates[1]}, {{"bu_wt", {"bu_bl"}}});
  ASSERT_TRUE(g3.ok());
  ASSERT_EQ(g3->node_count(), g1.node_count());
  for (int i = 0; i < g1.node_count(); ++i) EXPECT_EQ(g3->node(i).parts, g1.node(i).parts);
}

TEST(AndOrGraph, JsonParses) {
  const AndOrGraph g = Airplane();
  const nlohmann::json j = nlohmann::json::parse(g.ToJson());
  ASSERT_EQ(j.at("nodes").size(), 10u);
  ASSERT_EQ(j.at("steps").size(), 10u);
  EXPECT_EQ(j.at("parts").get<std::vector<std::string>>(), kAirplane);
  EXPECT_EQ(j.at("mates").size(), 3u);
  EXPECT_EQ(j.at("mates")[0].at("name"), "bu_bl");
  EXPECT_EQ(j.at("nodes")[0].at("parts").size(), 4u);
  for (const nlohmann::json& s : j.at("steps")) {
    const int result = s.at("result");
    const int a = s.at("children")[0];
    const int b = s.at("children")[1];
    Parts joined;
    for (const int c : {a, b}) {
      for (const nlohmann::json& p : j.at("nodes")[c].at("parts"))
        joined.insert(p.get<std::string>());
    }
    const std::vector<std::string> whole = j.at("nodes")[result].at("parts");
    EXPECT_EQ(joined, Parts(whole.begin(), whole.end()));
    EXPECT_EQ(s.at("mates").size(), 1u);
  }
}

TEST(AndOrGraph, JsonEscapesNames) {
  const Result<AndOrGraph> g =
      AndOrGraph::Build({"a\"quote", "b\\slash\n"}, {{"m\t1", "a\"quote", "b\\slash\n"}}, {});
  ASSERT_TRUE(g.ok());
  const nlohmann::json j = nlohmann::json::parse(g->ToJson());
  EXPECT_EQ(j.at("parts")[0], "a\"quote");
  EXPECT_EQ(j.at("parts")[1], "b\\slash\n");
  EXPECT_EQ(j.at("steps")[0].at("mates")[0], "m\t1");
}

TEST(AndOrGraph, DotHasEveryNodeAndStep) {
  const AndOrGraph g = Airplane();
  const std::string dot = g.ToDot();
  EXPECT_EQ(dot.rfind("digraph", 0), 0u);
  for (int i = 0; i < g.node_count(); ++i) {
    std::string label;
    for (const std::string& p : g.node(i).parts) label += (label.empty() ? "" : "\\n") + p;
    EXPECT_THAT(dot, HasSubstr("n" + std::to_string(i) + " [label=\"" + label + "\"]"));
  }
  size_t points = 0;
  for (size_t at = dot.find("shape=point"); at != std::string::npos;
       at = dot.find("shape=point", at + 1)) {
    ++points;
  }
  EXPECT_EQ(points, 10u);
  EXPECT_THAT(dot, HasSubstr("n0 -> s0;"));
}

democap::v1::AssemblySpec AirplaneSpec() {
  democap::v1::AssemblySpec spec;
  for (const std::string& name : kAirplane) {
    spec.add_classes()->set_name(name + "_class");
    auto* instance = spec.add_instances();
    instance->set_name(name);
    instance->set_part_class(name + "_class");
  }
  auto* tool = spec.add_classes();
  tool->set_name("screwdriver");
  tool->set_tool(true);
  auto* driver = spec.add_instances();
  driver->set_name("driver");
  driver->set_part_class("screwdriver");
  for (const Liaison& l : kAirplaneMates) {
    auto* m = spec.add_mates();
    m->set_name(l.name);
    m->set_part_a(l.part_a);
    m->set_part_b(l.part_b);
  }
  return spec;
}

TEST(AndOrGraph, FromSpecLeavesToolsOut) {
  democap::v1::AssemblySpec spec = AirplaneSpec();
  Result<AndOrGraph> g = AndOrGraph::FromSpec(spec);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->parts(), kAirplane);
  EXPECT_EQ(g->step_count(), 10);

  auto* p = spec.add_precedence();
  p->set_mate("bu_wt");
  p->add_after("bu_bl");
  g = AndOrGraph::FromSpec(spec);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->step_count(), 5);

  spec.mutable_mates(1)->set_part_b("driver");
  g = AndOrGraph::FromSpec(spec);
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().message(), "mates[1].part_b: 'driver' is a tool, not a part");

  spec = AirplaneSpec();
  spec.mutable_instances(2)->set_part_class("nope");
  g = AndOrGraph::FromSpec(spec);
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().message(), "instances[2].part_class: unknown class 'nope'");

  spec = AirplaneSpec();
  spec.mutable_instances(3)->set_name("cockpit");
  g = AndOrGraph::FromSpec(spec);
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().message(), "instances[3].name: duplicate instance 'cockpit'");
}

}  // namespace
}  // namespace democap::assembly
