#include "server/common/proto_json.h"

#include <google/protobuf/util/json_util.h>

namespace democap {

Result<std::string> MessageToJson(const google::protobuf::Message& message, JsonStyle style) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.add_whitespace = style.multiline;
  options.always_print_primitive_fields = style.print_defaults;
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(message, &out, options);
  if (!status.ok()) {
    return Internal(message.GetTypeName() + " to JSON: " + std::string(status.message()));
  }
  return out;
}

}  // namespace democap
