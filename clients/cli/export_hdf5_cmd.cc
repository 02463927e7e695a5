// democap export hdf5 ID... -o FILE: a robomimic-layout dataset (docs/hdf5.md).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "clients/cli/cli_common.h"
#include "democap/v1/archive.grpc.pb.h"

namespace democap::cli {

int RunExportHdf5(int argc, char** argv) {
  Flags f("democap export hdf5 ID... -o FILE [--valid-fraction F] [--seed N]",
          "Writes stored sessions (ended, of one assembly) as one HDF5 dataset in robomimic's\n"
          "layout: data/demo_N/{obs/*, actions, rewards, dones}, mask/{complete,train,valid}.\n"
          "The file appears only when complete (written as FILE.part, then renamed).");
  AddServerFlag(&f);
  f.Add("output", "FILE", "", "where to write (also -o FILE)");
  f.Add("valid-fraction", "F", "0.1", "share of demos in mask/valid, in [0, 1)");
  f.Add("seed", "N", "0", "seed of the train/valid split");
  f.Add("compression", "LEVEL", "4", "deflate level 1..9");
  for (int i = 3; i < argc; ++i)
    if (std::string(argv[i]) == "-o") argv[i] = const_cast<char*>("--output");
  if (int rc = ParseOrExit("export", &f, argc, argv, 3); rc >= 0) return rc;
  const auto& ids = f.positionals();
  if (ids.empty())
    return Fail("export", "expects: export hdf5 ID... -o FILE (see --help)"), kExitUsage;
  const std::string out = f.Get("output");
  if (out.empty() || out == "-")
    return Fail("export", "-o FILE: required (a file: HDF5 is not written to stdout)"), kExitUsage;
  auto fraction = f.GetDouble("valid-fraction");
  auto seed = f.GetInt("seed");
  auto level = f.GetInt("compression");
  for (const Status* s : {&fraction.status(), &seed.status(), &level.status()})
    if (!s->ok()) return Fail("export", s->message()), kExitUsage;
  if (*seed < 0) return Fail("export", "--seed: must be >= 0"), kExitUsage;

  democap::v1::ExportHdf5Request req;
  for (const auto& id : ids) req.add_session_ids(id);
  req.set_valid_fraction(*fraction);
  req.set_split_seed(static_cast<uint64_t>(*seed));
  req.set_compression_level(static_cast<int32_t>(*level));

  // Before asking the server: an unwritable path fails at once.
  const std::string tmp = out + ".part";
  std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
  if (!file) return Fail("export", "cannot write '" + tmp + "': " + std::strerror(errno));
  auto fail = [&](const std::string& why) {
    file.close();
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    return Fail("export", why);
  };

  auto stub = democap::v1::ArchiveService::NewStub(Connect(f));
  grpc::ClientContext ctx;
  auto reader = stub->ExportHdf5(&ctx, req);
  democap::v1::Hdf5Chunk chunk;
  int64_t received = 0, total = -1, samples = 0;
  int demos = 0;
  while (reader->Read(&chunk)) {
    if (chunk.offset() != received) {
      ctx.TryCancel();
      reader->Finish();
      return fail("server sent bytes at offset " + std::to_string(chunk.offset()) + ", expected " +
                  std::to_string(received));
    }
    file.write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    received += static_cast<int64_t>(chunk.data().size());
    total = chunk.total_bytes(), demos = chunk.demos(), samples = chunk.samples();
  }
  grpc::Status st = reader->Finish();
  if (!st.ok()) {
    file.close();
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    return FailRpc("export", st, f);
  }
  if (received != total)
    return fail("received " + std::to_string(received) + " of " + std::to_string(total) + " bytes");
  file.close();
  if (!file) return fail("writing '" + tmp + "' failed");
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) return fail("cannot rename '" + tmp + "' to '" + out + "': " + ec.message());
  std::fprintf(stderr, "wrote %d demos, %lld samples (%lld bytes) to %s\n", demos,
               static_cast<long long>(samples), static_cast<long long>(total), out.c_str());
  return kExitOk;
}

}  // namespace democap::cli
