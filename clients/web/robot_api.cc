// The bridge's robot preview routes (docs/web-viewer.md "Robot runs"):
// /api/workcell (WorkcellService.GetWorkcell: obstacles, table, robots with
// their chains and link meshes) and /api/robot_program (the run's program,
// compiled again from Session.robot_run_of for Session.workcell, which
// CompileRobotProgram does deterministically, with each segment's ticks in
// the run from the frames' program_sample).
#include "clients/web/bridge_api.h"
#include "clients/web/frame_json.h"
#include "clients/web/robot_timeline.h"

namespace democap::web::internal {

using nlohmann::json;

Reply Backend::Workcell(const Params& params) {
  if (auto bad = CheckParams(params, {"name"}, {"name"})) return *bad;
  democap::v1::GetWorkcellRequest req;
  req.set_name(params.at("name"));
  democap::v1::WorkcellInfo resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(std::chrono::seconds(10)));
  if (auto st = workcells_->GetWorkcell(&ctx, req, &resp); !st.ok()) return RpcError("name", st);
  return JsonReply(ProtoToJson(resp));
}

Reply Backend::RobotProgram(const Params& params) {
  if (auto bad = CheckParams(params, {"session"}, {"session"})) return *bad;
  democap::v1::Session session;
  {
    democap::v1::GetSessionRequest req;
    req.set_id(params.at("session"));
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(std::chrono::seconds(5)));
    if (auto st = sessions_->GetSession(&ctx, req, &session); !st.ok())
      return RpcError("session", st);
  }
  if (session.robot_run_of().empty() || session.workcell().empty())
    return JsonReply(json{{"error", "session: " + session.id() +
                                        " is not a robot run (no robot_run_of and workcell)"},
                          {"param", "session"}},
                     409);
  democap::v1::RobotProgram program;
  {
    democap::v1::CompileRobotProgramRequest req;
    req.set_session_id(session.robot_run_of());
    req.set_workcell(session.workcell());
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(std::chrono::seconds(60)));
    if (auto st = workcells_->CompileRobotProgram(&ctx, req, &program); !st.ok())
      return RpcError("session", st);
  }
  SampleTicks ticks;
  {
    democap::v1::GetFramesRequest req;
    req.set_session_id(session.id());
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(std::chrono::seconds(30)));
    auto reader = archive_->GetFrames(&ctx, req);
    democap::v1::Frame f;
    while (reader->Read(&f)) ticks.Add(f);
    if (auto st = reader->Finish(); !st.ok()) return RpcError("session", st);
  }
  json out = ProgramTimeline(program, ticks);
  out["session"] = session.id();
  out["robot_run_of"] = session.robot_run_of();
  out["workcell"] = session.workcell();
  return JsonReply(out);
}

}  // namespace democap::web::internal
