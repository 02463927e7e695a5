// libFuzzer target: the workcell loader (server/robot/workcell_loader.h) over
// arbitrary workcell.textproto text, parsed as ReadWorkcellSpec parses it,
// checked and built by BuildWorkcellModel (CheckWorkcellSpec, then each
// robot's URDF and kinematics) as LoadWorkcellFolder does, in the folder
// of server/workcells/kr5-cell (the seeds, the repository's workcells, name
// their URDFs and meshes relative to it).
#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <cstdint>
#include <string>

#include "democap/v1/workcell.pb.h"
#include "server/common/text_proto_errors.h"
#include "server/robot/workcell_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string folder = [] {
    spdlog::set_level(spdlog::level::off);
    return std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-cell";
  }();
  democap::v1::WorkcellSpec spec;
  google::protobuf::TextFormat::Parser parser;
  democap::FirstTextProtoError errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(reinterpret_cast<const char*>(data), size), &spec))
    return 0;
  const std::string file = "kr5-cell/workcell.textproto";
  auto model = democap::robot::BuildWorkcellModel(spec, folder, file);
  (void)model;
  return 0;
}
