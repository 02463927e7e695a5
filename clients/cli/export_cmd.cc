// democap export csv ID -o FILE (export hdf5: export_hdf5_cmd.cc)
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "clients/cli/cli_common.h"
#include "democap/v1/archive.grpc.pb.h"

namespace democap::cli {

int RunExport(int argc, char** argv) {
  if (argc > 2 && std::string(argv[2]) == "hdf5") return RunExportHdf5(argc, argv);
  Flags f("democap export csv ID -o FILE",
          "Writes a stored session as the seed's CSV record: one row per frame (time stamp,\n"
          "palm poses, finger poses, finger contacts, object poses, object grasped value)\n"
          "under a header row. FILE '-' is stdout. The file appears only when complete.");
  AddServerFlag(&f);
  f.Add("output", "FILE", "", "where to write (also -o FILE)");
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "-o") argv[i] = const_cast<char*>("--output");
  if (int rc = ParseOrExit("export", &f, argc, argv, 2); rc >= 0) return rc;
  const auto& pos = f.positionals();
  if (pos.size() != 2 || pos[0] != "csv")
    return Fail("export", "expects: export csv ID -o FILE (see --help)"), kExitUsage;
  const std::string out = f.Get("output");
  if (out.empty()) return Fail("export", "-o FILE: required ('-' for stdout)"), kExitUsage;

  auto stub = democap::v1::ArchiveService::NewStub(Connect(f));
  grpc::ClientContext ctx;
  democap::v1::ExportCsvRequest req;
  req.set_session_id(pos[1]);
  auto reader = stub->ExportCsv(&ctx, req);
  const std::string tmp = out == "-" ? "" : out + ".part";
  std::ofstream file;
  if (!tmp.empty()) {
    file.open(tmp, std::ios::binary | std::ios::trunc);
    if (!file) return Fail("export", "cannot write '" + tmp + "'");
  }
  democap::v1::CsvChunk chunk;
  int64_t rows = 0;
  while (reader->Read(&chunk)) {
    rows += chunk.rows();
    if (tmp.empty())
      std::fwrite(chunk.data().data(), 1, chunk.data().size(), stdout);
    else
      file.write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
  }
  grpc::Status st = reader->Finish();
  if (!st.ok()) {
    if (!tmp.empty()) std::filesystem::remove(tmp);
    return FailRpc("export", st, f);
  }
  if (!tmp.empty()) {
    file.close();
    if (!file) return Fail("export", "writing '" + tmp + "' failed");
    std::error_code ec;
    std::filesystem::rename(tmp, out, ec);
    if (ec) return Fail("export", "cannot rename '" + tmp + "' to '" + out + "': " + ec.message());
    std::fprintf(stderr, "wrote %lld frames of session %s to %s\n", static_cast<long long>(rows),
                 pos[1].c_str(), out.c_str());
  }
  return kExitOk;
}

}  // namespace democap::cli
