// democap record: a whole capture in one command — creates a session of an
// assembly, streams a hand source into it (as `track`), ends the session and
// prints its id.
#include <chrono>
#include <cstdio>
#include <thread>

#include "clients/cli/cli_common.h"
#include "democap/v1/session.grpc.pb.h"

namespace democap::cli {

int RunRecord(int argc, char** argv) {
  Flags f("democap record --assembly NAME --source SPEC [options]",
          "Creates a session of NAME, streams the hand source into it (see democap track\n"
          "--help for the sources and their options), ends the session and prints its id.\n"
          "The session is ended even when the source fails.");
  AddServerFlag(&f);
  f.Add("assembly", "NAME", "", "catalog assembly to demonstrate (required)");
  f.Add("name", "TEXT", "", "session name");
  f.Add("operator", "WHO", "", "who demonstrates");
  f.Add("hand-mapping", "", "",
        "give the session a hand mapping with its defaults: position control near the work,\n"
        "velocity control for long moves (docs/hand-mapping.md)");
  AddSourceFlags(&f);
  if (int rc = ParseOrExit("record", &f, argc, argv, 2); rc >= 0) return rc;
  if (f.Get("assembly").empty()) return Fail("record", "--assembly: required"), kExitUsage;
  if (f.Get("source").empty()) return Fail("record", "--source: required"), kExitUsage;
  if (int rc = CheckSource("record", f); rc >= 0) return rc;
  auto stub = democap::v1::SessionService::NewStub(Connect(f));
  democap::v1::Session s;
  {
    democap::v1::CreateSessionRequest req;
    req.set_assembly(f.Get("assembly"));
    req.set_name(f.Get("name"));
    req.set_operator_(f.Get("operator"));
    if (f.GetBool("hand-mapping")) req.mutable_hand_mapping();
    grpc::ClientContext ctx;
    if (auto st = stub->CreateSession(&ctx, req, &s); !st.ok()) return FailRpc("record", st, f);
  }
  const int rc = StreamSource("record", f, s.id());
  // Let the last samples' ticks run before ending.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  democap::v1::EndSessionRequest req;
  req.set_id(s.id());
  democap::v1::Session ended;
  grpc::ClientContext ctx;
  if (auto st = stub->EndSession(&ctx, req, &ended); !st.ok()) return FailRpc("record", st, f);
  if (f.GetBool("json"))
    std::printf("{\"session\":\"%s\",\"frames\":%lld}\n", ended.id().c_str(),
                static_cast<long long>(ended.frame_count()));
  else
    std::printf("%s\n", ended.id().c_str());
  return rc;
}

}  // namespace democap::cli
