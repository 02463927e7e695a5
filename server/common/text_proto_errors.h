// The first error protobuf's text-format parser reports, as "line L, column
// C: message" (1-based), for the spec readers' messages that name the file
// (assembly.textproto, workcell.textproto). Header-only; users link protobuf.
#pragma once

#include <string>

#include <google/protobuf/io/tokenizer.h>

namespace democap {

class FirstTextProtoError final : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (first.empty())
      first = "line " + std::to_string(line + 1) + ", column " + std::to_string(column + 1) + ": " +
              message;
  }
  std::string first;
};

}  // namespace democap
