#include "server/assembly/guidance.h"

#include <algorithm>
#include <cstdint>

namespace democap::assembly {
namespace {

std::uint32_t Opposite(std::uint32_t c) {
  c = std::min<std::uint32_t>(c, 255);
  return c <= 127 ? c + 128 : c - 128;
}

}  // namespace

democap::v1::Color ArrowColor(const democap::v1::Color& part) {
  democap::v1::Color arrow;
  arrow.set_r(Opposite(part.r()));
  arrow.set_g(Opposite(part.g()));
  arrow.set_b(Opposite(part.b()));
  arrow.set_alpha(kArrowAlpha);
  return arrow;
}

}  // namespace democap::assembly
