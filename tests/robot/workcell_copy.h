// A shipped workcell copied into a test's folder with its URDF and mesh
// paths made absolute, so a test server's workcells_dir can hold it (the
// shipped files name them relative to server/workcells/NAME).
#pragma once

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "server/robot/workcell_spec.h"

namespace democap::e2e {

// Writes server/workcells/`name` to `workcells_dir`/`name`; a failure is a
// test failure (check with ::testing::Test::HasFatalFailure()).
inline void CopyShippedWorkcell(const std::string& name,
                                const std::filesystem::path& workcells_dir) {
  namespace fs = std::filesystem;
  const fs::path src = fs::path(DEMOCAP_SOURCE_DIR) / "server/workcells" / name;
  auto spec = robot::ReadWorkcellSpec(src.string());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  for (auto& r : *spec->mutable_robots())
    r.set_urdf(fs::absolute(src / r.urdf()).lexically_normal().string());
  for (auto& o : *spec->mutable_obstacles())
    if (o.has_mesh()) o.set_mesh(fs::absolute(src / o.mesh()).lexically_normal().string());
  std::string text;
  ASSERT_TRUE(google::protobuf::TextFormat::PrintToString(*spec, &text));
  fs::create_directories(workcells_dir / name);
  std::ofstream(workcells_dir / name / robot::kWorkcellFile) << text;
}

}  // namespace democap::e2e
