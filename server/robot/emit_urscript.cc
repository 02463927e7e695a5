// Universal Robots URScript: one robot per script. A movej to the first
// sample, then a servoj stream through the rest, each servoj's t the time to
// its sample (the control cycle at stride 1), so the script keeps the
// trajectory's timing; joint values in radians after the workcell's
// controller table. Gripper and spindle are calls of functions the script
// defines over the tool's digital outputs (workcell paper §5.3).
// docs/robot-program.md.
#include <cctype>

#include "server/robot/emit_internal.h"

namespace democap::robot::internal {
namespace {

namespace v1 = democap::v1;

constexpr int kUrJoints = 6;
constexpr int kRadDecimals = 8;  // 1e-8 rad: far below a UR's encoder resolution

std::string Vector(const std::vector<double>& q) {
  std::string s = "[";
  for (size_t i = 0; i < q.size(); ++i) s += (i ? ", " : "") + Fixed(q[i], kRadDecimals);
  return s + "]";
}

std::string Name(const std::string& robot) {
  std::string s = "democap_";
  for (char c : robot) s += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return s;
}

constexpr char kFunctions[] = R"(  # Gripper and spindle (set the outputs to the cell's wiring).
  def gripper_close(width_m):
    set_tool_digital_out(0, False)
    set_tool_digital_out(1, True)
  end
  def gripper_open(width_m):
    set_tool_digital_out(1, False)
    set_tool_digital_out(0, True)
  end
  def screw_spindle(turns, pitch_m):
    set_standard_digital_out(0, True)
    while not get_standard_digital_in(0):
      sync()
    end
    set_standard_digital_out(0, False)
  end
)";

}  // namespace

Result<std::vector<EmittedFile>> EmitUrScript(const v1::RobotProgram& program,
                                              const v1::WorkcellSpec& cell,
                                              const EmitOptions& options) {
  if (program.robots_size() != 1) {
    std::string names;
    for (const auto& t : program.robots()) names += (names.empty() ? "" : ", ") + t.robot();
    return FailedPrecondition("URScript: a script drives one UR arm; this program has " +
                              std::to_string(program.robots_size()) + " robots (" + names + ")");
  }
  const auto& track = program.robots(0);
  const std::string who = "URScript: robot '" + track.robot() + "': ";
  if (track.joint_names_size() != kUrJoints)
    return FailedPrecondition(who + std::to_string(track.joint_names_size()) +
                              " joints; a UR arm has 6 (servoj takes 6 joint values)");
  if (track.samples_size() == 0) return FailedPrecondition(who + "no samples to move through");
  auto spec = SpecOf(cell, track);
  if (!spec.ok()) return spec.status();
  const auto motions = MotionSamples(track, options.stride);
  const auto at = InstructionsBySample(track);
  const std::string fn = Name(track.robot());
  std::string s = "def " + fn + "():\n";
  s += "  # democap robot program (docs/robot-program.md): session " + program.session_id() +
       ", assembly " + program.assembly() + ", workcell " + program.workcell() + ", robot " +
       track.robot() + "\n";
  s += "  # joint values in radians after the workcell's controller table (sign * q + offset);\n";
  s += "  # " + std::to_string(motions.size()) +
       " motions: movej to the first sample, servoj "
       "through the rest (stride " +
       std::to_string(options.stride) + ")\n";
  s += kFunctions;
  int64_t prev = -1;
  size_t segment = 0;
  for (int64_t k : motions) {
    while (segment < static_cast<size_t>(track.segments_size()) &&
           track.segments(static_cast<int>(segment)).first_sample() <= k) {
      std::string label = SegmentLabel(track.segments(static_cast<int>(segment)));
      s += "  # segment " + std::to_string(segment) + ": " + label + "\n";
      ++segment;
    }
    const auto& sample = track.samples(static_cast<int>(k));
    auto a = ControllerAxes(
        **spec, std::vector<double>(sample.position().begin(), sample.position().end()));
    if (!a.ok()) return a.status();
    if (prev < 0) {
      s += "  movej(" + Vector(*a) + ", a=1.0, v=0.5)\n";
    } else {
      const double dt = sample.t_s() - track.samples(static_cast<int>(prev)).t_s();
      if (!(dt > 0))
        return FailedPrecondition(who + "samples " + std::to_string(prev) + " and " +
                                  std::to_string(k) +
                                  " at the same time; servoj needs a positive t");
      s += "  servoj(" + Vector(*a) + ", t=" + Fixed(dt, 6) + ", lookahead_time=0.1, gain=300)\n";
    }
    prev = k;
    for (const v1::Instruction* in : at[static_cast<size_t>(k)]) {
      const std::string note = "  # t " + Fixed(in->t_s(), 3) + " s, step " +
                               std::to_string(in->step()) + ", part " + in->part() + "\n";
      switch (in->kind()) {
        case v1::INSTRUCTION_KIND_GRIPPER_CLOSE:
          s += "  gripper_close(" + Fixed(in->width_m(), 6) + ")" + note;
          break;
        case v1::INSTRUCTION_KIND_GRIPPER_OPEN:
          s += "  gripper_open(" + Fixed(in->width_m(), 6) + ")" + note;
          break;
        case v1::INSTRUCTION_KIND_SCREW:
          s += "  screw_spindle(" + Fixed(in->turns(), 4) + ", " + Fixed(in->pitch_m(), 7) + ")" +
               note;
          break;
        case v1::INSTRUCTION_KIND_SYNC:
          s += "  # sync " + std::to_string(in->sync_id()) + " (one robot: nothing to wait for)\n";
          break;
        default:
          return FailedPrecondition(who + "instruction at sample " + std::to_string(k) + ": kind " +
                                    std::to_string(in->kind()) + " has no URScript statement");
      }
    }
  }
  s += "  stopj(2.0)\nend\n" + fn + "()\n";
  return std::vector<EmittedFile>{{track.robot() + ".script", s}};
}

}  // namespace democap::robot::internal
