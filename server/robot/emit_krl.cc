// KUKA KRL: per robot a module `democap_<robot>` (.src + .dat). The .dat
// declares one E6AXIS via point per motion (axis values A1..A6 in degrees
// from the workcell's controller table), the .src moves through them with
// PTP, C_PTP-approximated except where an instruction follows (there the
// robot stops exactly: $OUT writes stop the advance run anyway), and calls
// the gripper and spindle subroutines (workcell paper §5.3: "a call to
// either the open or close gripper subroutines"), defined at the end of the
// .src over outputs named in the .dat. docs/robot-program.md.
#include <cmath>
#include <map>

#include "server/robot/emit_internal.h"

namespace democap::robot::internal {
namespace {

namespace v1 = democap::v1;

constexpr int kKrlAxes = 6;         // E6AXIS A1..A6 (E1..E6 are external axes)
constexpr size_t kKrlNameMax = 24;  // KRL identifiers and module names
constexpr int kDegDecimals = 4;     // 1e-4° ≈ 1.7 µrad; KRL REAL is a 32-bit float anyway

std::string ModuleName(const std::string& robot) {
  std::string s = "democap_";
  for (char c : robot) s += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return s.substr(0, kKrlNameMax);
}

std::string Deg(double rad) { return Fixed(rad * 180.0 / M_PI, kDegDecimals); }

std::string Comment(const std::string& text) {
  std::string s = "; " + text;
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s + "\n";
}

std::string Call(const v1::Instruction& in) {
  switch (in.kind()) {
    case v1::INSTRUCTION_KIND_GRIPPER_CLOSE:
      return "GRIPPER_CLOSE(" + Fixed(in.width_m() * 1000, 3) + ")";
    case v1::INSTRUCTION_KIND_GRIPPER_OPEN:
      return "GRIPPER_OPEN(" + Fixed(in.width_m() * 1000, 3) + ")";
    case v1::INSTRUCTION_KIND_SCREW:
      return "SCREW_SPINDLE(" + Fixed(in.turns(), 4) + ", " + Fixed(in.pitch_m() * 1000, 4) + ")";
    default:
      return "";
  }
}

constexpr char kSubroutines[] = R"(
DEF GRIPPER_CLOSE(WIDTH_MM:IN)
  REAL WIDTH_MM
  $ANOUT[GRIP_WIDTH_ANOUT]=WIDTH_MM/GRIP_STROKE_MM
  $OUT[GRIP_OPEN_OUT]=FALSE
  $OUT[GRIP_CLOSE_OUT]=TRUE
END

DEF GRIPPER_OPEN(WIDTH_MM:IN)
  REAL WIDTH_MM
  $ANOUT[GRIP_WIDTH_ANOUT]=WIDTH_MM/GRIP_STROKE_MM
  $OUT[GRIP_CLOSE_OUT]=FALSE
  $OUT[GRIP_OPEN_OUT]=TRUE
END

DEF SCREW_SPINDLE(TURNS:IN, PITCH_MM:IN)
  REAL TURNS, PITCH_MM
  $OUT[SPINDLE_OUT]=TRUE
  WAIT FOR $IN[SPINDLE_DONE_IN]
  $OUT[SPINDLE_OUT]=FALSE
END
)";

Result<std::vector<EmittedFile>> EmitTrack(const v1::RobotProgram& program,
                                           const v1::RobotTrack& track, const v1::RobotSpec& spec,
                                           const std::string& module, const EmitOptions& options) {
  const std::string who = "KRL: robot '" + track.robot() + "': ";
  if (track.joint_names_size() != kKrlAxes)
    return FailedPrecondition(who + std::to_string(track.joint_names_size()) +
                              " joints; a KRL E6AXIS carries the arm's 6 axes A1..A6");
  if (spec.controller_sign_size() == 0 || spec.controller_offset_rad_size() == 0)
    return FailedPrecondition(
        who +
        "no controller table (controller_sign, controller_offset_rad in the workcell "
        "spec): KRL takes the controller's axis values, which differ from the URDF's "
        "joint values by offsets and signs (docs/robot-program.md)");
  if (track.samples_size() == 0) return FailedPrecondition(who + "no samples to move through");
  const auto motions = MotionSamples(track, options.stride);
  const auto at = InstructionsBySample(track);
  std::map<int64_t, std::vector<int>> segments_at;
  for (int i = 0; i < track.segments_size(); ++i)
    segments_at[track.segments(i).first_sample()].push_back(i);

  std::string src = "&ACCESS RVP\n&REL 1\nDEF " + module + "( )\n";
  src += Comment("democap robot program (docs/robot-program.md): session " + program.session_id() +
                 ", assembly " + program.assembly() + ", workcell " + program.workcell() +
                 ", robot " + track.robot());
  src += Comment("axes A1..A6 in degrees: A = sign * q + offset (the workcell's controller table)");
  src += Comment(std::to_string(motions.size()) + " motions through the " +
                 std::to_string(track.samples_size()) + " samples of the " +
                 Fixed(program.control_cycle_s() * 1000, 3) + " ms trajectory (stride " +
                 std::to_string(options.stride) + "); the controller times the motions");
  src += "BAS(#INITMOV, 0)\n";
  src += "FOR I=1 TO 6\n  $VEL_AXIS[I]=VEL_AXIS_PCT\n  $ACC_AXIS[I]=ACC_AXIS_PCT\nENDFOR\n";
  src += "$APO.CPTP=APO_CPTP_PCT\n";
  std::string dat = "&ACCESS RVP\n&REL 1\nDEFDAT " + module + "\n";
  dat += Comment("wiring of the gripper and spindle subroutines: set to the cell's I/O");
  dat += "DECL INT GRIP_OPEN_OUT=1\nDECL INT GRIP_CLOSE_OUT=2\nDECL INT GRIP_WIDTH_ANOUT=1\n";
  dat += "DECL REAL GRIP_STROKE_MM=" + Fixed(spec.gripper().stroke_m() * 1000, 3) + "\n";
  dat += "DECL INT SPINDLE_OUT=3\nDECL INT SPINDLE_DONE_IN=3\n";
  dat += "DECL INT VEL_AXIS_PCT=20\nDECL INT ACC_AXIS_PCT=20\nDECL INT APO_CPTP_PCT=10\n";
  dat += "DECL INT I=0\n";
  int m = 0;
  for (int64_t k : motions) {
    ++m;
    for (int i : segments_at[k])
      src += Comment("segment " + std::to_string(i) + ": " + SegmentLabel(track.segments(i)));
    std::vector<double> q(track.samples(static_cast<int>(k)).position().begin(),
                          track.samples(static_cast<int>(k)).position().end());
    auto a = ControllerAxes(spec, q);
    if (!a.ok()) return a.status();
    dat += "DECL E6AXIS XP" + std::to_string(m) + "={";
    for (int j = 0; j < kKrlAxes; ++j)
      dat += (j ? ",A" : "A") + std::to_string(j + 1) + " " + Deg((*a)[static_cast<size_t>(j)]);
    dat += ",E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0}\n";
    const auto& here = at[static_cast<size_t>(k)];
    const bool stop = m == 1 || !here.empty() || k == motions.back();
    src += "PTP XP" + std::to_string(m) + (stop ? "" : " C_PTP") + "\n";
    for (const v1::Instruction* in : here) {
      const std::string what = Comment("t " + Fixed(in->t_s(), 3) + " s, step " +
                                       std::to_string(in->step()) + ", part " + in->part());
      if (in->kind() == v1::INSTRUCTION_KIND_SYNC) {
        src +=
            Comment("sync " + std::to_string(in->sync_id()) + " (one robot: nothing to wait for)");
        continue;
      }
      const std::string call = Call(*in);
      if (call.empty())
        return FailedPrecondition(who + "instruction at sample " + std::to_string(k) + ": kind " +
                                  std::to_string(in->kind()) + " has no KRL statement");
      src += call + " " + what;
    }
  }
  src += "END\n";
  src += kSubroutines;
  dat += "ENDDAT\n";
  return std::vector<EmittedFile>{{module + ".src", src}, {module + ".dat", dat}};
}

}  // namespace

Result<std::vector<EmittedFile>> EmitKrl(const v1::RobotProgram& program,
                                         const v1::WorkcellSpec& cell, const EmitOptions& options) {
  std::vector<EmittedFile> files;
  std::map<std::string, std::string> modules;
  for (const auto& track : program.robots()) {
    if (program.robots_size() > 1)
      for (const auto& in : track.instructions())
        if (in.kind() == v1::INSTRUCTION_KIND_SYNC)
          return FailedPrecondition(
              "KRL: robot '" + track.robot() + "': sync " + std::to_string(in.sync_id()) +
              " with another robot; one KRL program runs on one controller and has no "
              "statement that waits for another's");
    auto spec = SpecOf(cell, track);
    if (!spec.ok()) return spec.status();
    const std::string module = ModuleName(track.robot());
    if (auto [it, fresh] = modules.emplace(module, track.robot()); !fresh)
      return FailedPrecondition("KRL: robots '" + it->second + "' and '" + track.robot() +
                                "' both make the module name " + module);
    auto out = EmitTrack(program, track, **spec, module, options);
    if (!out.ok()) return out.status();
    for (auto& f : *out) files.push_back(std::move(f));
  }
  return files;
}

}  // namespace democap::robot::internal
