// democap resim ID: re-runs a stored session's recorded inputs into a new session.
#include <cstdio>

#include "clients/cli/cli_common.h"
#include "democap/v1/archive.grpc.pb.h"

namespace democap::cli {

int RunResim(int argc, char** argv) {
  Flags f("democap resim ID [--theta1 DEG] [--theta2 DEG] [--radius M] [--allow-changed]",
          "Re-simulates a stored session: its recorded hands go through the same tick into a\n"
          "new stored session. With unchanged settings every frame is identical to the\n"
          "original's, which it reports. Prints the new session id. Refused when the\n"
          "assembly's content hash changed since the capture, unless --allow-changed.");
  AddServerFlag(&f);
  f.Add("theta1", "DEG", "0", "mate angle threshold between Y axes (0: the assembly's)");
  f.Add("theta2", "DEG", "0", "mate angle threshold between Z axes (0: the assembly's)");
  f.Add("radius", "M", "0", "mate position threshold in metres (0: the assembly's)");
  f.Add("allow-changed", "", "", "go on although the assembly changed since the capture");
  if (int rc = ParseOrExit("resim", &f, argc, argv, 2); rc >= 0) return rc;
  if (f.positionals().size() != 1)
    return Fail("resim", "expects one session ID (see --help)"), kExitUsage;
  democap::v1::ResimulateRequest req;
  req.set_session_id(f.positionals()[0]);
  for (auto [flag, setter] : {std::pair{"theta1", &democap::v1::ResimulateRequest::set_theta1_deg},
                              std::pair{"theta2", &democap::v1::ResimulateRequest::set_theta2_deg},
                              std::pair{"radius", &democap::v1::ResimulateRequest::set_radius_m}}) {
    auto v = f.GetDouble(flag);
    if (!v.ok()) return Fail("resim", v.status().message()), kExitUsage;
    (req.*setter)(*v);
  }
  req.set_allow_changed_assembly(f.GetBool("allow-changed"));
  democap::v1::ResimulateResponse resp;
  grpc::ClientContext ctx;
  auto st = democap::v1::ArchiveService::NewStub(Connect(f))->Resimulate(&ctx, req, &resp);
  if (!st.ok()) return FailRpc("resim", st, f);
  if (f.GetBool("json")) {
    std::printf("%s\n", ToJson(resp).c_str());
  } else {
    std::printf("%s\n", resp.new_session_id().c_str());
    std::fprintf(stderr, "re-simulated %lld frames of session %s into session %s: ",
                 static_cast<long long>(resp.frames()), req.session_id().c_str(),
                 resp.new_session_id().c_str());
    if (resp.identical())
      std::fprintf(stderr, "identical to the original\n");
    else
      std::fprintf(stderr, "different from the original from tick %lld on (%s)\n",
                   static_cast<long long>(resp.first_difference_tick()),
                   resp.first_difference().c_str());
  }
  return kExitOk;
}

}  // namespace democap::cli
