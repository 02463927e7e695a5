// democap assembly list|show|graph
#include <cstdio>

#include "clients/cli/cli_common.h"
#include "democap/v1/session.grpc.pb.h"

namespace democap::cli {

int RunAssembly(int argc, char** argv) {
  const std::string sub = argc > 2 ? argv[2] : "";
  if (sub != "list" && sub != "show" && sub != "graph") {
    if (sub == "--help" || sub == "-h") {
      std::puts(
          "usage: democap assembly list | show NAME | graph NAME [--format json|dot]  (each takes "
          "--help)");
      return kExitOk;
    }
    std::fprintf(stderr, "democap assembly: expected list, show or graph, got '%s'\n", sub.c_str());
    return kExitUsage;
  }
  const std::string cmd = "assembly " + sub;
  Flags f("democap " + cmd + (sub == "list" ? "" : " NAME") +
              (sub == "graph" ? " [--format json|dot]" : ""),
          sub == "list" ? "Lists the assemblies of the server's catalog."
          : sub == "show"
              ? "Shows an assembly: its part classes, instances and mates."
              : "Prints the And/Or graph of an assembly's feasible steps (capture framework\n"
                "§II-C) as JSON or Graphviz DOT (render with: dot -Tpng).");
  AddServerFlag(&f);
  if (sub == "graph") f.Add("format", "F", "json", "json or dot");
  if (int rc = ParseOrExit(cmd, &f, argc, argv, 3); rc >= 0) return rc;
  auto stub = democap::v1::SessionService::NewStub(Connect(f));
  if (sub == "list") {
    democap::v1::ListAssembliesResponse resp;
    grpc::ClientContext ctx;
    auto st = stub->ListAssemblies(&ctx, {}, &resp);
    if (!st.ok()) return FailRpc(cmd, st, f);
    if (f.GetBool("json")) {
      std::printf("%s\n", ToJson(resp).c_str());
      return kExitOk;
    }
    for (const auto& a : resp.assemblies())
      std::printf("%-16s %2d parts %2d mates  %s\n", a.name().c_str(), a.instances_size(),
                  a.mates_size(), a.description().c_str());
    return kExitOk;
  }
  if (f.positionals().size() != 1)
    return Fail(cmd, "expects one assembly NAME (see --help)"), kExitUsage;
  if (sub == "graph" && f.Get("format") != "json" && f.Get("format") != "dot")
    return Fail(cmd, "--format: '" + f.Get("format") + "' is not json or dot"), kExitUsage;
  democap::v1::GetAssemblyRequest req;
  req.set_name(f.positionals()[0]);
  democap::v1::Assembly a;
  grpc::ClientContext ctx;
  auto st = stub->GetAssembly(&ctx, req, &a);
  if (!st.ok()) return FailRpc(cmd, st, f);
  if (sub == "graph") {
    const std::string& g = f.Get("format") == "dot" ? a.and_or_graph_dot() : a.and_or_graph_json();
    if (g.empty())
      return Fail(cmd, "assembly '" + a.name() + "' has no mates, so no assembly steps");
    std::fputs(g.c_str(), stdout);
    if (g.back() != '\n') std::fputc('\n', stdout);
    return kExitOk;
  }
  if (f.GetBool("json")) {
    for (auto& c : *a.mutable_classes()) {
      c.clear_vertices_m();
      c.clear_indices();
    }
    std::printf("%s\n", ToJson(a).c_str());
    return kExitOk;
  }
  std::printf("assembly %s: %s (content %s)\n", a.name().c_str(), a.description().c_str(),
              a.content_hash().c_str());
  for (const auto& c : a.classes())
    std::printf("  class %-14s %5d triangles  colour %u,%u,%u\n", c.name().c_str(),
                c.indices_size() / 3, c.color().r(), c.color().g(), c.color().b());
  for (const auto& i : a.instances()) {
    const auto& p = i.initial_pose().position_m();
    std::printf("  part  %-14s of %-12s at (%.3f, %.3f, %.3f) m\n", i.name().c_str(),
                i.part_class().c_str(), p.x(), p.y(), p.z());
  }
  for (const auto& m : a.mates()) std::printf("  mate  %s\n", m.c_str());
  return kExitOk;
}

}  // namespace democap::cli
