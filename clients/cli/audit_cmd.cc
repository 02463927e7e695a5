// democap audit, democap session delete ID (admin; docs/security.md).
#include <cstdio>

#include "clients/cli/cli_common.h"
#include "democap/v1/audit.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"

namespace democap::cli {

int RunAudit(int argc, char** argv) {
  Flags f("democap audit [--session ID] [--limit N] [--before ID]",
          "Lists who (token name, peer) created, ended, exported, planned, re-simulated,\n"
          "compiled, ran and deleted which session, newest first. Needs an admin token\n"
          "on a server with --tokens.");
  AddServerFlag(&f);
  f.Add("session", "ID", "", "only this session");
  f.Add("limit", "N", "100", "at most N entries (1..10000)");
  f.Add("before", "ID", "0", "entries older than this entry id (paging)");
  if (int rc = ParseOrExit("audit", &f, argc, argv, 2); rc >= 0) return rc;
  if (!f.positionals().empty()) return Fail("audit", "takes no arguments (see --help)"), kExitUsage;
  auto limit = f.GetInt("limit");
  auto before = f.GetInt("before");
  if (!limit.ok() || !before.ok())
    return Fail("audit", (!limit.ok() ? limit : before).status().message()), kExitUsage;
  democap::v1::ListAuditRequest req;
  req.set_session_id(f.Get("session"));
  req.set_limit(static_cast<int32_t>(*limit));
  req.set_before_id(*before);
  democap::v1::ListAuditResponse resp;
  grpc::ClientContext ctx;
  auto st = democap::v1::AuditService::NewStub(Connect(f))->ListAudit(&ctx, req, &resp);
  if (!st.ok()) return FailRpc("audit", st, f);
  if (f.GetBool("json")) {
    for (const auto& e : resp.entries()) std::printf("%s\n", ToJson(e).c_str());
    return kExitOk;
  }
  std::printf("%-6s %-20s %-14s %-8s %-16s %-24s %s\n", "ID", "TIME", "ACTION", "SESSION", "WHO",
              "PEER", "DETAIL");
  for (const auto& e : resp.entries())
    std::printf("%-6lld %-20s %-14s %-8s %-16s %-24s %s\n", static_cast<long long>(e.id()),
                FormatTime(e.time().seconds() * 1'000'000 + e.time().nanos() / 1000).c_str(),
                e.action().c_str(), e.session_id().empty() ? "-" : e.session_id().c_str(),
                e.principal().empty() ? "-" : e.principal().c_str(), e.peer().c_str(),
                e.detail().c_str());
  return kExitOk;
}

int RunSessionDelete(int argc, char** argv) {
  Flags f("democap session delete ID",
          "Deletes a stored (not live) session's frames, inputs and events and gives the\n"
          "space back; its row stays with 0 frames. Needs an admin token with --tokens.");
  AddServerFlag(&f);
  if (int rc = ParseOrExit("session delete", &f, argc, argv, 3); rc >= 0) return rc;
  if (f.positionals().size() != 1)
    return Fail("session delete", "expects one session ID (see --help)"), kExitUsage;
  democap::v1::DeleteSessionRequest req;
  req.set_id(f.positionals()[0]);
  democap::v1::DeleteSessionResponse resp;
  grpc::ClientContext ctx;
  auto st = democap::v1::SessionService::NewStub(Connect(f))->DeleteSession(&ctx, req, &resp);
  if (!st.ok()) return FailRpc("session delete", st, f);
  if (f.GetBool("json")) {
    std::printf("%s\n", ToJson(resp).c_str());
  } else {
    std::printf(
        "session %s deleted: %lld frames, %lld inputs, %lld events; file %lld -> %lld "
        "bytes (%s)\n",
        resp.id().c_str(), static_cast<long long>(resp.frames_deleted()),
        static_cast<long long>(resp.inputs_deleted()),
        static_cast<long long>(resp.events_deleted()),
        static_cast<long long>(resp.file_bytes_before()),
        static_cast<long long>(resp.file_bytes_after()), resp.reclaim().c_str());
  }
  return kExitOk;
}

}  // namespace democap::cli
