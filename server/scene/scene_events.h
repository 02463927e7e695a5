// Writing a tick's events into its frame, and joins that may fail (for the stages).
#pragma once

#include <string>
#include <vector>

#include "democap/v1/scene.pb.h"
#include "server/assembly/order_state.h"
#include "server/scene/physics_options.h"

namespace democap::scene {

inline const char* SideName(int side) { return side == 0 ? "left" : "right"; }
inline democap::v1::HandSide ProtoSide(int side) {
  return side == 0 ? democap::v1::HAND_SIDE_LEFT : democap::v1::HAND_SIDE_RIGHT;
}

inline democap::v1::Event* AddEvent(democap::v1::Frame* frame, democap::v1::EventKind kind,
                                    const std::string& part, const std::string& detail) {
  auto* e = frame->add_events();
  e->set_tick(frame->tick());
  e->set_kind(kind);
  e->set_part(part);
  e->set_detail(detail);
  return e;
}

// An ERROR event: a step of the tick (a join, merge or screw) that failed
// and was applied not at all; `cause` says why. Also logged, at most once a
// second per process (the count of those not logged with the next one).
void RecordError(democap::v1::Frame* frame, const std::string& part, const std::string& mate,
                 const std::string& cause);

// OrderState::Join, unless options.join_fault refuses the mate first.
Status Join(const PhysicsOptions& options, const std::string& mate,
            const assembly::AndOrGraph& graph, assembly::OrderState* order,
            std::vector<std::string>* made);

}  // namespace democap::scene
