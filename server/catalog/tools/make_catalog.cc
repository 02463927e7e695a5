// democap-make-catalog CATALOG_DIR: writes the demo assemblies' part meshes
// (airplane/*.obj, cassette/*.obj) under CATALOG_DIR, normally server/catalog.
// The specs (assembly.textproto) are written by hand and not touched.
#include <cstdio>
#include <cstring>

#include "server/catalog/tools/catalog_meshes.h"

int main(int argc, char** argv) {
  constexpr char kUsage[] =
      "usage: democap-make-catalog CATALOG_DIR\n"
      "Writes the demo assemblies' meshes (airplane/*.obj, cassette/*.obj) under CATALOG_DIR,\n"
      "e.g. server/catalog. Exit status: 0 ok, 1 a file could not be written, 2 bad usage.\n";
  if (argc == 2 && (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h"))) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (argc != 2 || argv[1][0] == '-') {
    std::fputs(kUsage, stderr);
    return 2;
  }
  if (auto s = democap::catalog::WriteCatalogMeshes(argv[1]); !s.ok()) {
    std::fprintf(stderr, "democap-make-catalog: %s\n", s.message().c_str());
    return 1;
  }
  return 0;
}
