// democap workcell list|show NAME, democap robot compile ID --workcell NAME
// -o DIR [--format json|csv|krl|urscript] and democap robot run ID
// --workcell NAME: the server's workcells, robot programs compiled for them
// (docs/robot-program.md) and run in the physics scene (docs/robot-run.md).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "clients/cli/cli_common.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "server/robot/program_emitters.h"

namespace democap::cli {
namespace {

namespace v1 = democap::v1;

// Writes `contents` to DIR/name through a temporary file, so a reader never
// sees half a program.
Status WriteFile(const std::filesystem::path& dir, const robot::EmittedFile& f) {
  const auto path = dir / f.name;
  const std::string tmp = path.string() + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << f.contents;
    if (!out) return IoError("cannot write '" + tmp + "'");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return IoError("cannot rename '" + tmp + "' to '" + path.string() + "': " + ec.message());
  return Status::Ok();
}

int Show(const v1::WorkcellInfo& w) {
  const auto& s = w.spec();
  std::printf("workcell %s: %s\n", w.name().c_str(), w.description().c_str());
  std::printf("  control cycle %.1f ms, tool speed %.3f m/s, acceleration %.3f m/s², %s\n",
              s.control_cycle_s() * 1000, s.max_tool_speed_m_s(), s.max_tool_accel_m_s2(),
              robot::ProgramLanguageName(s.language()).c_str());
  const auto& f = s.fixture_pose().position_m();
  std::printf("  fixture at (%.3f, %.3f, %.3f) m\n", f.x(), f.y(), f.z());
  for (int i = 0; i < s.robots_size(); ++i) {
    const auto& r = s.robots(i);
    const auto& b = r.base_pose().position_m();
    std::printf("  robot %s: %s, base (%.3f, %.3f, %.3f) m, flange %s, gripper stroke %.1f mm\n",
                r.name().c_str(), r.urdf().c_str(), b.x(), b.y(), b.z(), r.flange_link().c_str(),
                r.gripper().stroke_m() * 1000);
    if (i >= w.robot_info_size()) continue;
    for (int j = 0; j < w.robot_info(i).joints_size(); ++j) {
      const auto& jt = w.robot_info(i).joints(j);
      const bool table = r.controller_sign_size() == w.robot_info(i).joints_size() &&
                         r.controller_offset_rad_size() == w.robot_info(i).joints_size();
      std::printf("    joint %-16s [%9.2f, %8.2f] %s, %7.1f %s/s", jt.name().c_str(),
                  jt.prismatic() ? jt.lower() * 1000 : jt.lower() * 180 / M_PI,
                  jt.prismatic() ? jt.upper() * 1000 : jt.upper() * 180 / M_PI,
                  jt.prismatic() ? "mm" : "deg",
                  jt.prismatic() ? jt.velocity() * 1000 : jt.velocity() * 180 / M_PI,
                  jt.prismatic() ? "mm" : "deg");
      if (table)
        std::printf("  controller axis = %+.0f q %+.2f deg", r.controller_sign(j),
                    r.controller_offset_rad(j) * 180 / M_PI);
      std::printf("\n");
    }
  }
  for (const auto& o : s.obstacles())
    std::printf("  obstacle %s (%s)\n", o.name().c_str(),
                o.has_box_half_extents_m() ? "box" : o.mesh().c_str());
  return kExitOk;
}

}  // namespace

int RunWorkcell(int argc, char** argv) {
  const std::string sub = argc > 2 ? argv[2] : "";
  if (sub != "list" && sub != "show") {
    if (sub == "--help" || sub == "-h") {
      std::puts("usage: democap workcell list | show NAME  (each takes --help)");
      return kExitOk;
    }
    std::fprintf(stderr, "democap workcell: expected list or show, got '%s'\n", sub.c_str());
    return kExitUsage;
  }
  const std::string cmd = "workcell " + sub;
  Flags f("democap " + cmd + (sub == "list" ? "" : " NAME"),
          sub == "list" ? "Lists the workcells the server offers (its --workcells folder)."
                        : "Shows a workcell: control settings, fixture, robots with their joint\n"
                          "limits and controller tables, obstacles (workcell paper §5).");
  AddServerFlag(&f);
  if (int rc = ParseOrExit(cmd, &f, argc, argv, 3); rc >= 0) return rc;
  auto stub = v1::WorkcellService::NewStub(Connect(f));
  if (sub == "list") {
    if (!f.positionals().empty()) return Fail(cmd, "takes no arguments (see --help)"), kExitUsage;
    v1::ListWorkcellsResponse resp;
    grpc::ClientContext ctx;
    auto st = stub->ListWorkcells(&ctx, {}, &resp);
    if (!st.ok()) return FailRpc(cmd, st, f);
    if (f.GetBool("json")) {
      std::printf("%s\n", ToJson(resp).c_str());
      return kExitOk;
    }
    for (const auto& w : resp.workcells()) {
      std::string robots;
      for (const auto& r : w.robots()) robots += (robots.empty() ? "" : ",") + r;
      std::printf("%-16s robots %-12s %s\n", w.name().c_str(), robots.c_str(),
                  w.description().c_str());
    }
    return kExitOk;
  }
  if (f.positionals().size() != 1)
    return Fail(cmd, "expects one workcell NAME (see --help)"), kExitUsage;
  v1::GetWorkcellRequest req;
  req.set_name(f.positionals()[0]);
  v1::WorkcellInfo w;
  grpc::ClientContext ctx;
  auto st = stub->GetWorkcell(&ctx, req, &w);
  if (!st.ok()) return FailRpc(cmd, st, f);
  if (f.GetBool("json")) {
    std::printf("%s\n", ToJson(w, true).c_str());
    return kExitOk;
  }
  return Show(w);
}

// democap robot run ID --workcell NAME [--realtime] [--json] (docs/robot-run.md).
int RunProgram(int argc, char** argv) {
  const std::string cmd = "robot run";
  Flags f("democap robot run ID --workcell NAME [--realtime] [--json]",
          "Compiles the stored session's plan for the workcell and executes the program\n"
          "in a new stored session of the server's physics scene: robot links driven at\n"
          "the control cycle, the gripper holding parts by the grasp rules, mates and\n"
          "screws decided as for the demonstration. Prints per step ASSEMBLED or why\n"
          "not, and every link-part or link-table contact. Exit 0 when every step is\n"
          "ASSEMBLED with no contact, 1 otherwise.");
  AddServerFlag(&f);
  f.Add("workcell", "NAME", "", "the workcell to run in (democap workcell list)");
  f.Add("realtime", "", "", "pace the run at 50 Hz so live viewers can watch it");
  f.Add("mate-radius", "M", "0", "a stricter mate radius in metres (0: the assembly file's)");
  if (int rc = ParseOrExit(cmd, &f, argc, argv, 3); rc >= 0) return rc;
  if (f.positionals().size() != 1)
    return Fail(cmd, "expects one session ID (see --help)"), kExitUsage;
  if (f.Get("workcell").empty())
    return Fail(cmd, "--workcell NAME: required (democap workcell list)"), kExitUsage;
  auto radius = f.GetDouble("mate-radius");
  if (!radius.ok()) return Fail(cmd, radius.status().message()), kExitUsage;
  v1::RunRobotProgramRequest req;
  req.set_session_id(f.positionals()[0]);
  req.set_workcell(f.Get("workcell"));
  req.set_realtime(f.GetBool("realtime"));
  req.set_mate_radius_m(*radius);
  v1::RobotRunReport report;
  grpc::ClientContext ctx;
  auto st = v1::WorkcellService::NewStub(Connect(f))->RunRobotProgram(&ctx, req, &report);
  if (!st.ok()) return FailRpc(cmd, st, f);
  if (f.GetBool("json")) {
    std::printf("%s\n", ToJson(report, true).c_str());
  } else {
    std::printf(
        "robot run %s of session %s in %s: %lld ticks, %lld samples; compile %.2f s, "
        "run %.2f s, tick p99 %.2f ms\n",
        report.session_id().c_str(), report.robot_run_of().c_str(), report.workcell().c_str(),
        static_cast<long long>(report.ticks()), static_cast<long long>(report.program_samples()),
        report.compile_wall_s(), report.run_wall_s(), report.tick_p99_ms());
    for (const auto& s : report.steps())
      std::printf(
          "  step %d %-8s %-12s %-12s %s\n", s.step(), s.mate().c_str(), s.part().c_str(),
          v1::RunStepOutcome_Name(s.outcome()).substr(sizeof("RUN_STEP_OUTCOME_") - 1).c_str(),
          s.detail().c_str());
    for (const auto& c : report.collisions())
      std::printf("  collision at tick %lld: %s link %s with %s, %.2f mm deep (step %d, %s%s)\n",
                  static_cast<long long>(c.tick()), c.robot().c_str(), c.link().c_str(),
                  !c.other_robot().empty()
                      ? ("robot " + c.other_robot() + " link " + c.other_link()).c_str()
                  : c.part().empty() ? "the table"
                                     : c.part().c_str(),
                  c.depth_m() * 1000, c.step(), v1::SegmentKind_Name(c.segment()).c_str(),
                  c.collision_checked() ? "" : ", not collision-checked");
  }
  if (report.all_assembled()) return kExitOk;
  int assembled = 0;
  for (const auto& s : report.steps()) assembled += s.outcome() == v1::RUN_STEP_OUTCOME_ASSEMBLED;
  return Fail(cmd, std::to_string(assembled) + " of " + std::to_string(report.steps_size()) +
                       " steps assembled, " + std::to_string(report.collisions_size()) +
                       " collision(s)");
}

int RunRobot(int argc, char** argv) {
  const std::string sub = argc > 2 ? argv[2] : "";
  if (sub == "run") return RunProgram(argc, argv);
  if (sub != "compile") {
    if (sub == "--help" || sub == "-h") {
      std::puts(
          "usage: democap robot compile ID --workcell NAME -o DIR [--format F]\n"
          "       democap robot run ID --workcell NAME [--realtime] [--json]  (each --help)");
      return kExitOk;
    }
    std::fprintf(stderr, "democap robot: expected compile or run, got '%s'\n", sub.c_str());
    return kExitUsage;
  }
  const std::string cmd = "robot compile";
  Flags f(
      "democap robot compile ID --workcell NAME -o DIR [--format json|csv|krl|urscript] "
      "[--stride N]",
      "Compiles the assembly plan of a stored session into a robot program for a\n"
      "workcell (workcell paper §5: fine motions by Jacobian control, gross moves\n"
      "between steps, gripper calls at grasps and releases) and writes it to DIR:\n"
      "json: program.json (every field: docs/robot-program.md); csv: ROBOT.csv\n"
      "(t_s and the URDF joint values per sample); krl: democap_ROBOT.src and .dat\n"
      "(KUKA); urscript: ROBOT.script (Universal Robots, one robot). Formats that\n"
      "cannot express the program say why and write nothing.");
  // No --json: the program's files are the output (--format json for JSON).
  f.Add("server", "ADDR", kDefaultServer, "democap-server address (host:port)");
  f.Add("workcell", "NAME", "", "the workcell to compile for (democap workcell list)");
  f.Add("output", "DIR", "", "folder to write the program's files into (also -o DIR)");
  f.Add("format", "F", "", "json, csv, krl or urscript (default: the workcell's language)");
  f.Add("stride", "N", "1", "krl and urscript: a motion every N samples (1: every cycle)");
  f.Add("cycle", "S", "0", "control cycle in seconds (0: the workcell's)");
  f.Add("speed", "M_S", "0", "maximum tool speed (0: the workcell's)");
  for (int i = 3; i < argc; ++i)
    if (std::string(argv[i]) == "-o") argv[i] = const_cast<char*>("--output");
  if (int rc = ParseOrExit(cmd, &f, argc, argv, 3); rc >= 0) return rc;
  if (f.positionals().size() != 1)
    return Fail(cmd, "expects one session ID (see --help)"), kExitUsage;
  if (f.Get("workcell").empty())
    return Fail(cmd, "--workcell NAME: required (democap workcell list)"), kExitUsage;
  const std::string out = f.Get("output");
  if (out.empty()) return Fail(cmd, "-o DIR: required"), kExitUsage;
  Result<v1::ProgramLanguage> language = v1::PROGRAM_LANGUAGE_UNSPECIFIED;
  if (!f.Get("format").empty()) language = robot::ParseProgramLanguage(f.Get("format"));
  if (!language.ok()) return Fail(cmd, "--format: " + language.status().message()), kExitUsage;
  auto stride = f.GetInt("stride");
  auto cycle = f.GetDouble("cycle");
  auto speed = f.GetDouble("speed");
  if (!stride.ok()) return Fail(cmd, stride.status().message()), kExitUsage;
  if (*stride < 1 || *stride > 100000) return Fail(cmd, "--stride: must be 1..100000"), kExitUsage;
  for (const auto* r : {&cycle, &speed})
    if (!r->ok()) return Fail(cmd, r->status().message()), kExitUsage;

  auto stub = v1::WorkcellService::NewStub(Connect(f));
  v1::WorkcellInfo cell;
  {
    v1::GetWorkcellRequest req;
    req.set_name(f.Get("workcell"));
    grpc::ClientContext ctx;
    auto st = stub->GetWorkcell(&ctx, req, &cell);
    if (!st.ok()) return FailRpc(cmd, st, f);
  }
  v1::CompileRobotProgramRequest req;
  req.set_session_id(f.positionals()[0]);
  req.set_workcell(f.Get("workcell"));
  req.mutable_options()->set_control_cycle_s(*cycle);
  req.mutable_options()->set_max_tool_speed_m_s(*speed);
  v1::RobotProgram program;
  {
    grpc::ClientContext ctx;
    auto st = stub->CompileRobotProgram(&ctx, req, &program);
    if (!st.ok()) return FailRpc(cmd, st, f);
  }
  robot::EmitOptions options;
  options.stride = static_cast<int>(*stride);
  const auto lang =
      *language == v1::PROGRAM_LANGUAGE_UNSPECIFIED ? cell.spec().language() : *language;
  auto files = robot::EmitProgram(program, cell.spec(), lang, options);
  if (!files.ok()) return Fail(cmd, files.status().message());
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return Fail(cmd, "cannot create '" + out + "': " + ec.message());
  for (const auto& file : *files)
    if (Status s = WriteFile(out, file); !s.ok()) return Fail(cmd, s.message());
  size_t samples = 0;
  for (const auto& t : program.robots()) samples += static_cast<size_t>(t.samples_size());
  std::fprintf(stderr, "compiled session %s for %s: %d robot(s), %zu samples, %.2f s; wrote",
               program.session_id().c_str(), program.workcell().c_str(), program.robots_size(),
               samples, program.duration_s());
  for (const auto& file : *files)
    std::fprintf(stderr, " %s", (std::filesystem::path(out) / file.name).c_str());
  std::fprintf(stderr, "\n");
  return kExitOk;
}

}  // namespace democap::cli
