#include "server/assembly/guidance.h"

#include <gtest/gtest.h>

namespace democap::assembly {
namespace {

democap::v1::Color Rgb(unsigned r, unsigned g, unsigned b, double alpha = 1.0) {
  democap::v1::Color c;
  c.set_r(r);
  c.set_g(g);
  c.set_b(b);
  c.set_alpha(alpha);
  return c;
}

TEST(Guidance, ArrowColourBoundaries) {
  const democap::v1::Color a = ArrowColor(Rgb(127, 128, 0));
  EXPECT_EQ(a.r(), 255u);  // 127 ≤ 127: + 128
  EXPECT_EQ(a.g(), 0u);    // 128 > 127: − 128
  EXPECT_EQ(a.b(), 128u);
  const democap::v1::Color b = ArrowColor(Rgb(255, 0, 128));
  EXPECT_EQ(b.r(), 127u);
  EXPECT_EQ(b.g(), 128u);
  EXPECT_EQ(b.b(), 0u);
}

TEST(Guidance, EachChannelOnItsOwn) {
  const democap::v1::Color a = ArrowColor(Rgb(10, 200, 127));
  EXPECT_EQ(a.r(), 138u);
  EXPECT_EQ(a.g(), 72u);
  EXPECT_EQ(a.b(), 255u);
}

TEST(Guidance, ApplyingTwiceGivesThePartColourBack) {
  for (unsigned c = 0; c <= 255; ++c) {
    const democap::v1::Color twice = ArrowColor(ArrowColor(Rgb(c, c, c)));
    EXPECT_EQ(twice.r(), c);
    const democap::v1::Color once = ArrowColor(Rgb(c, c, c));
    EXPECT_LE(once.r(), 255u);
    EXPECT_EQ(once.r() > c ? once.r() - c : c - once.r(), 128u);
  }
}

TEST(Guidance, HalfTransparent) {
  EXPECT_EQ(ArrowColor(Rgb(1, 2, 3, 1.0)).alpha(), 0.5);
  EXPECT_EQ(ArrowColor(Rgb(1, 2, 3, 0.0)).alpha(), 0.5);
}

TEST(Guidance, OutOfRangeChannelsReadAs255) {
  const democap::v1::Color a = ArrowColor(Rgb(300, 256, 1000));
  EXPECT_EQ(a.r(), 127u);
  EXPECT_EQ(a.g(), 127u);
  EXPECT_EQ(a.b(), 127u);
}

}  // namespace
}  // namespace democap::assembly
