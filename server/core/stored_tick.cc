#include "server/core/stored_tick.h"

namespace democap::core {

StoredTickInput TakeStoredTickInput(democap::v1::Frame* frame) {
  StoredTickInput in;
  if (frame->has_hand_mapping()) {
    in.mapping = frame->hand_mapping();
    frame->clear_hand_mapping();
  }
  for (auto& hs : *frame->mutable_hands()) {
    hs.clear_contacts();
    if (hs.has_tracked()) {
      *hs.mutable_hand() = hs.tracked();
      hs.clear_tracked();
      hs.clear_mode();
      hs.clear_neutral_m();
      hs.clear_target_distance_m();
    }
    (hs.hand().side() == democap::v1::HAND_SIDE_LEFT ? in.hands.left : in.hands.right) = hs.hand();
  }
  google::protobuf::RepeatedPtrField<democap::v1::Event> kept;
  for (const auto& e : frame->events()) {
    if (e.kind() == democap::v1::EVENT_KIND_SESSION_ENDED)
      in.ended = true;
    else if (!IsSceneEvent(e.kind()))
      *kept.Add() = e;
  }
  frame->mutable_events()->Swap(&kept);
  frame->clear_parts();
  frame->clear_arrows();
  frame->clear_tutorial();
  return in;
}

}  // namespace democap::core
