// The emitters' dispatch, their shared checks, and the two plain formats:
// JSON (proto3 JSON mapping, proto field names) and CSV.
#include "server/robot/program_emitters.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <set>

#include "server/robot/emit_internal.h"

namespace democap::robot {
namespace {

namespace v1 = democap::v1;

// Shortest text that reads back as the same double.
std::string Exact(double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

Result<std::vector<EmittedFile>> EmitJson(const v1::RobotProgram& program) {
  google::protobuf::util::JsonPrintOptions opt;
  opt.add_whitespace = true;
  opt.preserve_proto_field_names = true;
  std::string out;
  const auto st = google::protobuf::util::MessageToJsonString(program, &out, opt);
  if (!st.ok()) return Internal("program to JSON: " + std::string(st.message()));
  return std::vector<EmittedFile>{{"program.json", out}};
}

// One file per robot: a header "t_s,<joint names>" (URDF joint values,
// radians or metres), then one row per sample.
Result<std::vector<EmittedFile>> EmitCsv(const v1::RobotProgram& program) {
  std::vector<EmittedFile> files;
  for (const auto& track : program.robots()) {
    EmittedFile f{track.robot() + ".csv", "t_s"};
    for (const auto& j : track.joint_names()) f.contents += "," + j;
    f.contents += "\n";
    for (const auto& s : track.samples()) {
      f.contents += Exact(s.t_s());
      for (double q : s.position()) f.contents += "," + Exact(q);
      f.contents += "\n";
    }
    files.push_back(std::move(f));
  }
  return files;
}

}  // namespace

namespace internal {

Status CheckTrack(const v1::RobotTrack& track) {
  const std::string who = "robot '" + track.robot() + "': ";
  if (track.robot().empty()) return InvalidArgument("robots[].robot: missing");
  const int n = track.joint_names_size();
  if (n == 0) return InvalidArgument(who + "joint_names: empty");
  double t_prev = -INFINITY;
  for (int i = 0; i < track.samples_size(); ++i) {
    const auto& s = track.samples(i);
    const std::string where = who + "samples[" + std::to_string(i) + "]";
    if (s.position_size() != n)
      return InvalidArgument(where + ".position: " + std::to_string(s.position_size()) +
                             " values for " + std::to_string(n) + " joints");
    for (double q : s.position())
      if (!std::isfinite(q)) return InvalidArgument(where + ".position: not finite");
    if (!std::isfinite(s.t_s()) || s.t_s() < t_prev)
      return InvalidArgument(where + ".t_s: " + std::to_string(s.t_s()) +
                             " before the sample ahead");
    t_prev = s.t_s();
  }
  for (int i = 0; i < track.instructions_size(); ++i)
    if (track.instructions(i).sample() < 0 ||
        track.instructions(i).sample() >= track.samples_size())
      return InvalidArgument(who + "instructions[" + std::to_string(i) +
                             "].sample: " + std::to_string(track.instructions(i).sample()) +
                             " outside the " + std::to_string(track.samples_size()) + " samples");
  for (int i = 0; i < track.segments_size(); ++i) {
    const auto& g = track.segments(i);
    if (g.first_sample() < 0 || g.last_sample() < g.first_sample() ||
        g.last_sample() >= track.samples_size())
      return InvalidArgument(who + "segments[" + std::to_string(i) + "]: samples " +
                             std::to_string(g.first_sample()) + ".." +
                             std::to_string(g.last_sample()) + " outside 0.." +
                             std::to_string(track.samples_size() - 1));
  }
  return Status::Ok();
}

Result<const v1::RobotSpec*> SpecOf(const v1::WorkcellSpec& cell, const v1::RobotTrack& track) {
  std::string known;
  for (const auto& r : cell.robots()) {
    if (r.name() == track.robot()) return &r;
    known += (known.empty() ? "" : ", ") + r.name();
  }
  return FailedPrecondition("robot '" + track.robot() + "' is not in workcell '" + cell.name() +
                            "' (robots: " + known + ")");
}

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s(buf);
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

std::vector<std::vector<const v1::Instruction*>> InstructionsBySample(const v1::RobotTrack& t) {
  std::vector<std::vector<const v1::Instruction*>> out(static_cast<size_t>(t.samples_size()));
  for (const auto& in : t.instructions()) out[static_cast<size_t>(in.sample())].push_back(&in);
  return out;
}

std::string SegmentLabel(const v1::ProgramSegment& g) {
  std::string kind = v1::SegmentKind_Name(g.kind());
  if (kind.rfind("SEGMENT_KIND_", 0) == 0) kind = kind.substr(13);
  std::string s = kind + (g.step() >= 0 ? " step " + std::to_string(g.step()) : " (no step)");
  if (g.kind() == v1::SEGMENT_KIND_GROSS && !g.collision_checked())
    s += ", gross, not collision-checked";
  if (!g.note().empty()) s += ": " + g.note();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

}  // namespace internal

std::vector<int64_t> MotionSamples(const v1::RobotTrack& track, int stride) {
  const int64_t n = track.samples_size();
  std::set<int64_t> keep;
  if (n == 0) return {};
  for (int64_t i = 0; i < n; i += std::max(stride, 1)) keep.insert(i);
  keep.insert(n - 1);
  for (const auto& g : track.segments()) {
    keep.insert(std::clamp<int64_t>(g.first_sample(), 0, n - 1));
    keep.insert(std::clamp<int64_t>(g.last_sample(), 0, n - 1));
  }
  for (const auto& in : track.instructions())
    keep.insert(std::clamp<int64_t>(in.sample(), 0, n - 1));
  return {keep.begin(), keep.end()};
}

Result<std::vector<double>> ControllerAxes(const v1::RobotSpec& robot,
                                           const std::vector<double>& q) {
  const int n = static_cast<int>(q.size());
  const std::string who = "robot '" + robot.name() + "': ";
  if (robot.controller_offset_rad_size() != 0 && robot.controller_offset_rad_size() != n)
    return InvalidArgument(
        who + "controller_offset_rad: " + std::to_string(robot.controller_offset_rad_size()) +
        " values for " + std::to_string(n) + " joints");
  if (robot.controller_sign_size() != 0 && robot.controller_sign_size() != n)
    return InvalidArgument(who +
                           "controller_sign: " + std::to_string(robot.controller_sign_size()) +
                           " values for " + std::to_string(n) + " joints");
  std::vector<double> a(q);
  for (int i = 0; i < n; ++i) {
    if (robot.controller_sign_size()) a[i] *= robot.controller_sign(i);
    if (robot.controller_offset_rad_size()) a[i] += robot.controller_offset_rad(i);
  }
  return a;
}

Result<v1::ProgramLanguage> ParseProgramLanguage(const std::string& name) {
  for (auto [text, lang] :
       {std::pair{"json", v1::PROGRAM_LANGUAGE_JSON}, std::pair{"csv", v1::PROGRAM_LANGUAGE_CSV},
        std::pair{"krl", v1::PROGRAM_LANGUAGE_KRL},
        std::pair{"urscript", v1::PROGRAM_LANGUAGE_URSCRIPT}})
    if (name == text || name == v1::ProgramLanguage_Name(lang)) return lang;
  return InvalidArgument("unknown program format '" + name + "' (json, csv, krl or urscript)");
}

std::string ProgramLanguageName(v1::ProgramLanguage language) {
  switch (language) {
    case v1::PROGRAM_LANGUAGE_CSV:
      return "csv";
    case v1::PROGRAM_LANGUAGE_KRL:
      return "krl";
    case v1::PROGRAM_LANGUAGE_URSCRIPT:
      return "urscript";
    default:
      return "json";
  }
}

Result<std::vector<EmittedFile>> EmitProgram(const v1::RobotProgram& program,
                                             const v1::WorkcellSpec& cell,
                                             v1::ProgramLanguage language,
                                             const EmitOptions& options) {
  if (options.stride < 1)
    return InvalidArgument("stride: must be at least 1, not " + std::to_string(options.stride));
  if (program.robots_size() == 0) return InvalidArgument("robots: the program has no robot");
  std::set<std::string> names;
  for (const auto& track : program.robots()) {
    DEMOCAP_RETURN_IF_ERROR(internal::CheckTrack(track));
    if (!names.insert(track.robot()).second)
      return InvalidArgument("robots: robot '" + track.robot() + "' has two tracks");
  }
  switch (language) {
    case v1::PROGRAM_LANGUAGE_CSV:
      return EmitCsv(program);
    case v1::PROGRAM_LANGUAGE_KRL:
      return internal::EmitKrl(program, cell, options);
    case v1::PROGRAM_LANGUAGE_URSCRIPT:
      return internal::EmitUrScript(program, cell, options);
    case v1::PROGRAM_LANGUAGE_JSON:
    case v1::PROGRAM_LANGUAGE_UNSPECIFIED:
      return EmitJson(program);
    default:
      break;
  }
  return InvalidArgument("language: unknown program language " + std::to_string(language));
}

}  // namespace democap::robot
