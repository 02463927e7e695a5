// Bitmask helpers over part indices, shared by the And/Or graph's builder
// (and_or_graph_build.cc) and its queries (and_or_graph.cc). Internal to
// server/assembly.
#pragma once

#include <bit>
#include <cstdint>
#include <vector>

namespace democap::assembly::internal {

using Mask = std::uint32_t;  // bit i: part i (AndOrGraph::kMaxParts fit)

inline Mask Bit(int i) { return Mask{1} << i; }

inline int Lowest(Mask m) { return std::countr_zero(m); }

// The set bits of `m`, lowest first.
inline std::vector<int> Indices(Mask m) {
  std::vector<int> out;
  for (; m != 0; m &= m - 1) out.push_back(Lowest(m));
  return out;
}

}  // namespace democap::assembly::internal
