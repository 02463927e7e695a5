// democap plan ID -o plan.json: the robot-independent assembly plan of a stored session.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "clients/cli/cli_common.h"
#include "democap/v1/archive.grpc.pb.h"

namespace democap::cli {

int RunPlan(int argc, char** argv) {
  Flags f(
      "democap plan ID -o FILE [--cutoff HZ] [--max-spacing F] [--min-spacing F] [--fine-radius M] "
      "[--straight-turn DEG] [--samples] [--allow-changed]",
      "Extracts the assembly plan of a stored session (workcell paper §4, §5.1): the\n"
      "sequence performed, per step the grasp, approach and departure transforms, gross\n"
      "motion start and goal, fine-motion key locations and screw operations, as JSON\n"
      "(format: docs/plan-format.md). FILE '-' is stdout.");
  AddServerFlag(&f);
  f.Add("output", "FILE", "", "where to write the plan JSON (also -o FILE)");
  f.Add("cutoff", "HZ", "0", "fine-motion low-pass cut-off (0: 10 Hz)");
  f.Add("max-spacing", "F", "0", "key spacing on straight parts, fraction of arc length (0: 0.10)");
  f.Add("min-spacing", "F", "0", "key spacing at the highest curvature (0: 0.01)");
  f.Add("fine-radius", "M", "0", "fine motion within this distance of grasp or mate (0: 0.05)");
  f.Add("straight-turn", "DEG", "0",
        "a path turning less than this per maximal key step is straight (0: 10)");
  f.Add("samples", "", "",
        "also the raw and filtered fine-motion paths (for plots: docs/tools/plot_plan.py)");
  f.Add("allow-changed", "", "",
        "go on although the assembly's content hash changed since the capture");
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "-o") argv[i] = const_cast<char*>("--output");
  if (int rc = ParseOrExit("plan", &f, argc, argv, 2); rc >= 0) return rc;
  if (f.positionals().size() != 1)
    return Fail("plan", "expects one session ID (see --help)"), kExitUsage;
  const std::string out = f.Get("output");
  if (out.empty()) return Fail("plan", "-o FILE: required ('-' for stdout)"), kExitUsage;
  democap::v1::ExtractPlanRequest req;
  req.set_session_id(f.positionals()[0]);
  for (auto [flag, setter] :
       {std::pair{"cutoff", &democap::v1::ExtractPlanRequest::set_cutoff_hz},
        std::pair{"max-spacing", &democap::v1::ExtractPlanRequest::set_max_key_spacing},
        std::pair{"min-spacing", &democap::v1::ExtractPlanRequest::set_min_key_spacing},
        std::pair{"fine-radius", &democap::v1::ExtractPlanRequest::set_fine_radius_m},
        std::pair{"straight-turn", &democap::v1::ExtractPlanRequest::set_straight_turn_deg}}) {
    auto v = f.GetDouble(flag);
    if (!v.ok()) return Fail("plan", v.status().message()), kExitUsage;
    (req.*setter)(*v);
  }
  req.set_include_samples(f.GetBool("samples"));
  req.set_allow_changed_assembly(f.GetBool("allow-changed"));
  democap::v1::AssemblyPlan plan;
  grpc::ClientContext ctx;
  auto st = democap::v1::ArchiveService::NewStub(Connect(f))->ExtractPlan(&ctx, req, &plan);
  if (!st.ok()) return FailRpc("plan", st, f);
  const std::string json = ToJson(plan, true);
  if (out == "-") {
    std::fputs(json.c_str(), stdout);
    return kExitOk;
  }
  const std::string tmp = out + ".part";
  {
    std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
    file << json;
    if (!file) return Fail("plan", "cannot write '" + tmp + "'");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) return Fail("plan", "cannot rename '" + tmp + "' to '" + out + "': " + ec.message());
  std::fprintf(stderr, "wrote the plan of session %s (%d steps) to %s\n", req.session_id().c_str(),
               plan.steps_size(), out.c_str());
  return kExitOk;
}

}  // namespace democap::cli
