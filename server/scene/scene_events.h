// Writing a tick's events into its frame (for the stages).
#pragma once

#include <string>

#include "democap/v1/scene.pb.h"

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

}  // namespace democap::scene
