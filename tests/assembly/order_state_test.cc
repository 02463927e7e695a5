#include "server/assembly/order_state.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace democap::assembly {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using Parts = std::set<std::string>;

AndOrGraph Airplane(const std::vector<Precedence>& precedence = {}) {
  Result<AndOrGraph> g = AndOrGraph::Build({"cockpit", "wing_top", "body_upper", "body_lower"},
                                           {{"bu_bl", "body_upper", "body_lower"},
                                            {"bu_wt", "body_upper", "wing_top"},
                                            {"wt_c", "wing_top", "cockpit"}},
                                           precedence);
  EXPECT_TRUE(g.ok()) << g.status().ToString();
  return std::move(g).value();
}

TEST(OrderState, StartsWithEveryPartAlone) {
  const AndOrGraph g = Airplane();
  const OrderState s = OrderState::Start(g);
  EXPECT_THAT(s.sub_assemblies(), ElementsAre(Parts{"cockpit"}, Parts{"wing_top"},
                                              Parts{"body_upper"}, Parts{"body_lower"}));
  EXPECT_THAT(s.mates_done(), IsEmpty());
  EXPECT_FALSE(s.complete());
  EXPECT_EQ(s.SubAssemblyOf("nope"), nullptr);
  ASSERT_NE(s.SubAssemblyOf("cockpit"), nullptr);
  EXPECT_EQ(*s.SubAssemblyOf("cockpit"), Parts{"cockpit"});
}

// §II-C's order: step 8 (C + WT), step 5 (+ BU), then BL.
TEST(OrderState, TheSeedsOrder) {
  const AndOrGraph g = Airplane();
  OrderState s = OrderState::Start(g);
  std::vector<std::string> made;
  ASSERT_TRUE(s.Join(g, "wt_c", &made).ok());
  EXPECT_THAT(made, ElementsAre("wt_c"));
  EXPECT_EQ(*s.SubAssemblyOf("cockpit"), (Parts{"cockpit", "wing_top"}));
  EXPECT_EQ(s.SubAssemblyOf("cockpit"), s.SubAssemblyOf("wing_top"));
  EXPECT_THAT(s.NextPartners(g, "cockpit"), ElementsAre("body_upper"));
  EXPECT_TRUE(g.Completable(s.sub_assemblies()));

  ASSERT_TRUE(s.Join(g, "bu_wt").ok());
  EXPECT_THAT(s.NextPartners(g, "wing_top"), ElementsAre("body_lower"));
  ASSERT_TRUE(s.Join(g, "bu_bl").ok());
  EXPECT_TRUE(s.complete());
  EXPECT_EQ(s.mates_done(), (std::set<std::string>{"bu_bl", "bu_wt", "wt_c"}));
  EXPECT_THAT(s.NextPartners(g, "cockpit"), IsEmpty());
}

TEST(OrderState, RefusedJoinsLeaveTheStateUnchanged) {
  const AndOrGraph g = Airplane({{"bu_wt", {"bu_bl"}}});
  OrderState s = OrderState::Start(g);
  const OrderState before = s;

  Status st = s.Join(g, "nope");
  EXPECT_EQ(st.code(), Code::kNotFound);
  EXPECT_EQ(s, before);

  st = s.Join(g, "bu_wt");
  EXPECT_EQ(st.code(), Code::kFailedPrecondition);
  EXPECT_EQ(st.message(), "mate 'bu_wt' only after 'bu_bl'");
  EXPECT_EQ(s, before);

  ASSERT_TRUE(s.Join(g, "bu_bl").ok());
  EXPECT_NE(s, before);
  const OrderState joined = s;
  st = s.Join(g, "bu_bl");
  EXPECT_EQ(st.code(), Code::kFailedPrecondition);
  EXPECT_EQ(st.message(),
            "mate 'bu_bl': 'body_upper' and 'body_lower' are already one sub-assembly");
  EXPECT_EQ(s, joined);
  EXPECT_TRUE(s.Join(g, "bu_wt").ok());
}

// Closing a ring makes both liaisons between the two sub-assemblies at once.
TEST(OrderState, ClosingARingMakesTwoMates) {
  Result<AndOrGraph> g = AndOrGraph::Build(
      {"a", "b", "c", "d"},
      {{"ab", "a", "b"}, {"bc", "b", "c"}, {"cd", "c", "d"}, {"da", "d", "a"}}, {});
  ASSERT_TRUE(g.ok());
  OrderState s = OrderState::Start(*g);
  ASSERT_TRUE(s.Join(*g, "ab").ok());
  ASSERT_TRUE(s.Join(*g, "bc").ok());
  std::vector<std::string> made;
  ASSERT_TRUE(s.Join(*g, "da", &made).ok());
  EXPECT_THAT(made, ElementsAre("cd", "da"));
  EXPECT_TRUE(s.complete());
  EXPECT_EQ(s.mates_done().size(), 4u);
  EXPECT_EQ(s.Join(*g, "cd").code(), Code::kFailedPrecondition);
}

}  // namespace
}  // namespace democap::assembly
