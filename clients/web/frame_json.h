// The JSON the web viewer's page reads: a compact form of democap.v1.Frame
// for the 50 Hz live stream and the replay chunks, and protobuf's canonical
// JSON for everything read once (sessions, assemblies, events). The format is
// documented in docs/web-viewer.md; doubles are printed shortest-round-trip,
// so the page sees exactly the stored values.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

#include <google/protobuf/message.h>

#include "democap/v1/scene.pb.h"
#include "democap/v1/viewer.pb.h"

namespace democap::web {

// Compact frame: {tick, time_us, wall_time_us, lateness_us, parts[], hands[],
// arrows[], tutorial?, robots?, events[]} (field by field in docs/web-viewer.md).
nlohmann::json FrameToJson(const democap::v1::Frame& frame);

// One live message: {"type":"update", frame, dropped_total, dropped_since_last,
// status, bridge_dropped}. `bridge_dropped`: updates the bridge itself dropped
// for this page because the page read too slowly.
nlohmann::json UpdateToJson(const democap::v1::SceneUpdate& update, int64_t bridge_dropped);

// protobuf's JSON mapping with the .proto field names, enums by name and
// default-valued fields printed, parsed into a json value.
nlohmann::json ProtoToJson(const google::protobuf::Message& message);

// Lower-case short name of an enum value: EVENT_KIND_GRASP -> "grasp".
std::string ShortEnumName(const std::string& full_name, const std::string& prefix);

}  // namespace democap::web
