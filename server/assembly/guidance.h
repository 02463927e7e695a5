// Visual guidance (capture framework §II-D; DESIGN "Guidance"): the colour of
// the arrows drawn from a grasped part to the parts it may join next. Which
// parts those are is AndOrGraph::NextPartners.
#pragma once

#include "democap/v1/geometry.pb.h"

namespace democap::assembly {

// "The arrow is half transparent" (§II-D).
inline constexpr double kArrowAlpha = 0.5;

// Per channel c' = c + 128 if c ≤ 127, else c − 128 (§II-D): the arrow stands
// out against its part. Channels above 255 (invalid) are read as 255. Alpha
// is kArrowAlpha whatever the part's.
democap::v1::Color ArrowColor(const democap::v1::Color& part);

}  // namespace democap::assembly
