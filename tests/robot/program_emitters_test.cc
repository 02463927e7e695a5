// The robot program emitters (server/robot/program_emitters.h), read back by
// the readers of program_readers.h: KRL and URScript carry one motion per
// sample (or per stride, with every segment end and instruction sample), the
// axis values are the trajectory's through the controller table, the
// gripper and screw calls follow the motion of their sample; CSV has one row
// per sample; JSON reads back equal; programs a language cannot express are
// refused with the reason.
#include "server/robot/program_emitters.h"

#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "tests/robot/program_readers.h"

namespace democap::robot {
namespace {

namespace v1 = democap::v1;
using testing::ReadKrl;
using testing::ReadProgram;
using testing::ReadUrScript;

constexpr double kCycleS = 0.004;
constexpr int kSamples = 50;

v1::WorkcellSpec Cell() {
  v1::WorkcellSpec cell;
  cell.set_name("test-cell");
  auto* r = cell.add_robots();
  r->set_name("kr5");
  r->mutable_gripper()->set_stroke_m(0.08);
  for (double o : {0.0, -M_PI / 2, M_PI / 2, 0.0, 0.0, 0.0}) r->add_controller_offset_rad(o);
  for (double s : {-1, 1, 1, -1, 1, -1}) r->add_controller_sign(s);
  return cell;
}

v1::RobotTrack Track(const std::string& robot, int joints) {
  v1::RobotTrack t;
  t.set_robot(robot);
  for (int j = 0; j < joints; ++j) t.add_joint_names("j" + std::to_string(j + 1));
  for (int i = 0; i < kSamples; ++i) {
    auto* s = t.add_samples();
    s->set_t_s(i * kCycleS);
    for (int j = 0; j < joints; ++j) {
      s->add_position(0.3 * std::sin(0.05 * i + j) - 0.1 * j);
      s->add_velocity(0.3 * 0.05 / kCycleS * std::cos(0.05 * i + j));
    }
  }
  const std::pair<v1::SegmentKind, std::pair<int, int>> segments[] = {
      {v1::SEGMENT_KIND_GROSS, {0, 9}},
      {v1::SEGMENT_KIND_APPROACH, {10, 19}},
      {v1::SEGMENT_KIND_FINE, {20, 39}},
      {v1::SEGMENT_KIND_DEPART, {40, 49}}};
  for (const auto& [kind, range] : segments) {
    auto* g = t.add_segments();
    g->set_kind(kind);
    g->set_step(kind == v1::SEGMENT_KIND_GROSS ? -1 : 0);
    g->set_first_sample(range.first);
    g->set_last_sample(range.second);
  }
  auto instruct = [&](v1::InstructionKind kind, int sample) {
    auto* in = t.add_instructions();
    in->set_kind(kind);
    in->set_sample(sample);
    in->set_t_s(sample * kCycleS);
    in->set_step(0);
    in->set_part("bolt");
    return in;
  };
  instruct(v1::INSTRUCTION_KIND_GRIPPER_CLOSE, 20)->set_width_m(0.012);
  auto* screw = instruct(v1::INSTRUCTION_KIND_SCREW, 27);
  screw->set_turns(11.43);
  screw->set_pitch_m(0.0007);
  instruct(v1::INSTRUCTION_KIND_GRIPPER_OPEN, 39)->set_width_m(0.04);
  return t;
}

v1::RobotProgram Program() {
  v1::RobotProgram p;
  p.set_session_id("7");
  p.set_assembly("airplane");
  p.set_workcell("test-cell");
  p.set_control_cycle_s(kCycleS);
  p.set_duration_s((kSamples - 1) * kCycleS);
  *p.add_robots() = Track("kr5", 6);
  return p;
}

// URDF joint values from the controller's axis values read back.
std::vector<double> Urdf(const v1::RobotSpec& r, const std::vector<double>& a) {
  std::vector<double> q(a.size());
  for (size_t j = 0; j < a.size(); ++j)
    q[j] = (a[j] - r.controller_offset_rad(static_cast<int>(j))) *
           r.controller_sign(static_cast<int>(j));
  return q;
}

// The motions read equal the samples MotionSamples selects, each call after
// the motion of its instruction's sample.
void ExpectMotionsMatch(const ReadProgram& read, const v1::RobotTrack& track,
                        const v1::RobotSpec& spec, int stride, double tolerance_rad,
                        const std::vector<std::string>& call_names) {
  ASSERT_TRUE(read.error.empty()) << read.error;
  const auto selected = MotionSamples(track, stride);
  ASSERT_EQ(read.motions.size(), selected.size());
  size_t calls = 0;
  for (size_t m = 0; m < selected.size(); ++m) {
    const auto& sample = track.samples(static_cast<int>(selected[m]));
    const auto q = Urdf(spec, read.motions[m].axes_rad);
    ASSERT_EQ(q.size(), static_cast<size_t>(sample.position_size()));
    for (size_t j = 0; j < q.size(); ++j)
      EXPECT_NEAR(q[j], sample.position(static_cast<int>(j)), tolerance_rad)
          << "motion " << m << " joint " << j;
    for (const auto& call : read.motions[m].calls) {
      ASSERT_LT(calls, static_cast<size_t>(track.instructions_size()));
      const auto& in = track.instructions(static_cast<int>(calls++));
      EXPECT_EQ(in.sample(), selected[m]) << call.name;
      EXPECT_EQ(call.name, call_names[static_cast<size_t>(in.kind()) - 1]);
    }
  }
  EXPECT_EQ(calls, static_cast<size_t>(track.instructions_size()));
}

const std::vector<std::string> kKrlCalls = {"GRIPPER_OPEN", "GRIPPER_CLOSE", "SCREW_SPINDLE"};
const std::vector<std::string> kUrCalls = {"gripper_open", "gripper_close", "screw_spindle"};

TEST(KrlEmitter, OneMotionPerSampleWithTheTrajectorysAxisValues) {
  const auto program = Program();
  auto files = EmitProgram(program, Cell(), v1::PROGRAM_LANGUAGE_KRL);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 2u);
  EXPECT_EQ((*files)[0].name, "democap_kr5.src");
  EXPECT_EQ((*files)[1].name, "democap_kr5.dat");
  const auto read = ReadKrl((*files)[0].contents, (*files)[1].contents);
  // 1e-4° written: half of it plus rounding.
  ExpectMotionsMatch(read, program.robots(0), Cell().robots(0), 1, 0.6e-4 * M_PI / 180, kKrlCalls);
  EXPECT_EQ(read.motions.size(), static_cast<size_t>(kSamples));
  // Exact stops at the first and last motion and before every call; C_PTP elsewhere.
  for (size_t m = 0; m < read.motions.size(); ++m)
    EXPECT_EQ(read.motions[m].exact,
              m == 0 || m + 1 == read.motions.size() || !read.motions[m].calls.empty())
        << m;
  EXPECT_NEAR(read.motions[20].calls.at(0).args.at(0), 12.0, 1e-9);  // mm
  EXPECT_NEAR(read.motions[27].calls.at(0).args.at(0), 11.43, 1e-9);
  EXPECT_NEAR(read.motions[27].calls.at(0).args.at(1), 0.7, 1e-9);  // pitch mm
}

TEST(KrlEmitter, HomeOfTheKr5IsTheControllersMasteringPose) {
  // URDF zero: upper arm up, forearm forward = KUKA's A2 -90°, A3 +90°.
  auto program = Program();
  for (auto& s : *program.mutable_robots(0)->mutable_samples())
    for (auto& q : *s.mutable_position()) q = 0;
  auto files = EmitProgram(program, Cell(), v1::PROGRAM_LANGUAGE_KRL);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  EXPECT_NE((*files)[1].contents.find(
                "DECL E6AXIS XP1={A1 0.0000,A2 -90.0000,A3 90.0000,A4 0.0000,A5 0.0000,A6 0.0000,"),
            std::string::npos)
      << (*files)[1].contents.substr(0, 800);
}

TEST(KrlEmitter, StrideKeepsSegmentEndsAndInstructionSamples) {
  const auto program = Program();
  EmitOptions o;
  o.stride = 8;
  auto files = EmitProgram(program, Cell(), v1::PROGRAM_LANGUAGE_KRL, o);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  const auto read = ReadKrl((*files)[0].contents, (*files)[1].contents);
  ExpectMotionsMatch(read, program.robots(0), Cell().robots(0), 8, 0.6e-4 * M_PI / 180, kKrlCalls);
  // 0, 8, ..., 48 (7), the last 49, segment ends 9, 10, 19, 20, 39, instruction 27: 14.
  EXPECT_EQ(read.motions.size(), 14u);
}

TEST(UrScriptEmitter, ServojStreamKeepsTheTrajectorysValuesAndTiming) {
  const auto program = Program();
  auto files = EmitProgram(program, Cell(), v1::PROGRAM_LANGUAGE_URSCRIPT);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 1u);
  EXPECT_EQ((*files)[0].name, "kr5.script");
  const auto read = ReadUrScript((*files)[0].contents);
  ExpectMotionsMatch(read, program.robots(0), Cell().robots(0), 1, 0.6e-8, kUrCalls);
  ASSERT_EQ(read.motions.size(), static_cast<size_t>(kSamples));
  double t = 0;
  for (size_t m = 1; m < read.motions.size(); ++m) {
    EXPECT_NEAR(read.motions[m].t_s, kCycleS, 1e-9) << m;
    t += read.motions[m].t_s;
  }
  EXPECT_NEAR(t, program.robots(0).samples(kSamples - 1).t_s(), 1e-6);
  EXPECT_NEAR(read.motions[20].calls.at(0).args.at(0), 0.012, 1e-9);
}

TEST(CsvEmitter, OneRowPerSampleAndAHeaderNamingTheJoints) {
  const auto program = Program();
  auto files = EmitProgram(program, Cell(), v1::PROGRAM_LANGUAGE_CSV);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 1u);
  EXPECT_EQ((*files)[0].name, "kr5.csv");
  std::istringstream in((*files)[0].contents);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_s,j1,j2,j3,j4,j5,j6");
  int rows = 0;
  while (std::getline(in, line)) {
    const auto v = testing::Numbers(line);
    ASSERT_EQ(v.size(), 7u) << line;
    const auto& s = program.robots(0).samples(rows);
    EXPECT_EQ(v[0], s.t_s());
    for (int j = 0; j < 6; ++j) EXPECT_EQ(v[static_cast<size_t>(j) + 1], s.position(j));
    ++rows;
  }
  EXPECT_EQ(rows, kSamples);
}

TEST(JsonEmitter, ReadsBackEqual) {
  const auto program = Program();
  auto files = EmitProgram(program, Cell(), v1::PROGRAM_LANGUAGE_JSON);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 1u);
  EXPECT_EQ((*files)[0].name, "program.json");
  v1::RobotProgram back;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage((*files)[0].contents, &back).ok());
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(program, back));
}

void ExpectRefused(const Result<std::vector<EmittedFile>>& r, Code code, const std::string& part) {
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), code) << r.status().ToString();
  EXPECT_NE(r.status().message().find(part), std::string::npos) << r.status().message();
}

TEST(Emitters, RefuseWhatTheLanguageCannotExpress) {
  auto two = Program();
  *two.add_robots() = Track("kr5b", 6);
  ExpectRefused(EmitProgram(two, Cell(), v1::PROGRAM_LANGUAGE_URSCRIPT), Code::kFailedPrecondition,
                "URScript: a script drives one UR arm; this program has 2 robots (kr5, kr5b)");
  auto seven = Program();
  *seven.mutable_robots(0) = Track("kr5", 7);
  ExpectRefused(EmitProgram(seven, Cell(), v1::PROGRAM_LANGUAGE_URSCRIPT),
                Code::kFailedPrecondition, "URScript: robot 'kr5': 7 joints; a UR arm has 6");
  ExpectRefused(EmitProgram(seven, Cell(), v1::PROGRAM_LANGUAGE_KRL), Code::kFailedPrecondition,
                "KRL: robot 'kr5': 7 joints; a KRL E6AXIS carries the arm's 6 axes A1..A6");
  auto no_table = Cell();
  no_table.mutable_robots(0)->clear_controller_sign();
  ExpectRefused(EmitProgram(Program(), no_table, v1::PROGRAM_LANGUAGE_KRL),
                Code::kFailedPrecondition, "KRL: robot 'kr5': no controller table");
  auto short_table = Cell();
  short_table.mutable_robots(0)->mutable_controller_offset_rad()->RemoveLast();
  ExpectRefused(EmitProgram(Program(), short_table, v1::PROGRAM_LANGUAGE_URSCRIPT),
                Code::kInvalidArgument,
                "robot 'kr5': controller_offset_rad: 5 values for 6 joints");
  auto stranger = Program();
  stranger.mutable_robots(0)->set_robot("ur5");
  ExpectRefused(EmitProgram(stranger, Cell(), v1::PROGRAM_LANGUAGE_KRL), Code::kFailedPrecondition,
                "robot 'ur5' is not in workcell 'test-cell' (robots: kr5)");
  auto synced = two;
  auto* sync = synced.mutable_robots(1)->add_instructions();
  sync->set_kind(v1::INSTRUCTION_KIND_SYNC);
  sync->set_sync_id(3);
  auto cell2 = Cell();
  *cell2.add_robots() = cell2.robots(0);
  cell2.mutable_robots(1)->set_name("kr5b");
  ExpectRefused(EmitProgram(synced, cell2, v1::PROGRAM_LANGUAGE_KRL), Code::kFailedPrecondition,
                "KRL: robot 'kr5b': sync 3 with another robot");
  // Without the sync, two robots are two KRL modules.
  auto both = EmitProgram(two, cell2, v1::PROGRAM_LANGUAGE_KRL);
  ASSERT_TRUE(both.ok()) << both.status().ToString();
  EXPECT_EQ(both->size(), 4u);
}

TEST(Emitters, RefuseMalformedPrograms) {
  auto p = Program();
  p.mutable_robots(0)->mutable_samples(3)->mutable_position()->RemoveLast();
  ExpectRefused(EmitProgram(p, Cell(), v1::PROGRAM_LANGUAGE_CSV), Code::kInvalidArgument,
                "robot 'kr5': samples[3].position: 5 values for 6 joints");
  p = Program();
  p.mutable_robots(0)->mutable_instructions(1)->set_sample(kSamples);
  ExpectRefused(EmitProgram(p, Cell(), v1::PROGRAM_LANGUAGE_KRL), Code::kInvalidArgument,
                "robot 'kr5': instructions[1].sample: 50 outside the 50 samples");
  p = Program();
  p.mutable_robots(0)->mutable_samples(5)->set_t_s(0);
  ExpectRefused(EmitProgram(p, Cell(), v1::PROGRAM_LANGUAGE_JSON), Code::kInvalidArgument,
                "robot 'kr5': samples[5].t_s");
  EmitOptions o;
  o.stride = 0;
  ExpectRefused(EmitProgram(Program(), Cell(), v1::PROGRAM_LANGUAGE_KRL, o), Code::kInvalidArgument,
                "stride: must be at least 1, not 0");
}

TEST(Emitters, LanguageNames) {
  for (const char* n : {"json", "csv", "krl", "urscript"}) {
    auto l = ParseProgramLanguage(n);
    ASSERT_TRUE(l.ok()) << n;
    EXPECT_EQ(ProgramLanguageName(*l), n);
  }
  auto bad = ParseProgramLanguage("rapid");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "unknown program format 'rapid' (json, csv, krl or urscript)");
}

}  // namespace
}  // namespace democap::robot
