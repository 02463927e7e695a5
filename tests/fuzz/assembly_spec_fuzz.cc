// libFuzzer target: the assembly spec loader (server/scene/assembly_loader.h)
// over arbitrary assembly.textproto text, parsed as LoadAssemblyFolder parses
// it and built by BuildAssemblyModel. The folder holds links to every mesh of
// the catalog (server/catalog/*/*.obj, names distinct), so the seeds (the
// catalog's own specs) load whole; a mesh path may also name any other file.
#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include <unistd.h>

#include "democap/v1/assembly_spec.pb.h"
#include "server/common/text_proto_errors.h"
#include "server/scene/assembly_loader.h"

namespace fs = std::filesystem;

namespace {

std::string MeshFolder() {
  const fs::path dir =
      fs::temp_directory_path() / ("democap-fuzz-meshes-" + std::to_string(getpid()));
  fs::create_directories(dir);
  for (const auto& sub : fs::directory_iterator(fs::path(DEMOCAP_SOURCE_DIR) / "server/catalog")) {
    if (!sub.is_directory()) continue;
    for (const auto& f : fs::directory_iterator(sub.path()))
      if (f.path().extension() == ".obj" && !fs::exists(dir / f.path().filename()))
        fs::create_symlink(f.path(), dir / f.path().filename());
  }
  return dir.string();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string folder = [] {
    spdlog::set_level(spdlog::level::off);
    return MeshFolder();
  }();
  // Colliders are cached by mesh; a fresh cache now and then keeps the
  // fuzzer's memory bounded while the catalog's meshes stay mostly cached.
  static std::shared_ptr<democap::geometry::PointColliderCache> cache;
  static int uses = 0;
  if (!cache || ++uses % 256 == 0)
    cache = std::make_shared<democap::geometry::PointColliderCache>();

  democap::v1::AssemblySpec spec;
  google::protobuf::TextFormat::Parser parser;
  democap::FirstTextProtoError errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(reinterpret_cast<const char*>(data), size), &spec))
    return 0;
  auto model = democap::scene::BuildAssemblyModel(spec, folder, "fuzz/assembly.textproto", cache);
  (void)model;
  return 0;
}
