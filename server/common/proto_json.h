// The one writer of protobuf messages as JSON: protobuf's canonical JSON
// mapping with the field names of the .proto files (snake_case, as
// docs/plan-format.md and docs/web-viewer.md show them), enums by name,
// 64-bit integers as strings. The CLI's --json output and the web viewer's
// session, assembly and event JSON go through it.
//
// Pure; may be called from any thread.
#pragma once

#include <string>

#include <google/protobuf/message.h>

#include "server/common/status.h"

namespace democap {

struct JsonStyle {
  bool multiline = false;       // indented, ending in a newline; else one line
  bool print_defaults = false;  // fields at their default (0, "", false) printed too
};

// INTERNAL naming the message type when protobuf cannot print it (it never
// fails for democap's messages, which hold no Any).
Result<std::string> MessageToJson(const google::protobuf::Message& message, JsonStyle style = {});

}  // namespace democap
