#include "server/export/hdf5_dataset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>

#include "server/export/hdf5_file.h"
#include "server/export/obs_row.h"

namespace democap::exporter {
namespace {

using internal::GrowingDataset;
using internal::Hid;

constexpr int kGraspHysteresisFrames = 5;  // capture framework §II-E (scene/grasp_classifier.h)

template <typename T>
hid_t NativeType();
template <>
hid_t NativeType<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
hid_t NativeType<uint8_t>() {
  return H5T_NATIVE_UINT8;
}
template <>
hid_t NativeType<int64_t>() {
  return H5T_NATIVE_INT64;
}

// One dataset and its block of rows not yet written.
template <typename T>
class Column {
 public:
  static Result<Column> Create(hid_t group, const std::string& name, std::vector<hsize_t> inner,
                               int deflate) {
    auto ds =
        GrowingDataset::Create(group, name, NativeType<T>(), std::move(inner), kBlockRows, deflate);
    if (!ds.ok()) return ds.status();
    Column c;
    c.ds_ = std::move(ds).value();
    c.buf_.reserve(kBlockRows * c.ds_.row_size());
    return c;
  }
  Status Row(const T* v) {
    buf_.insert(buf_.end(), v, v + ds_.row_size());
    return buf_.size() >= kBlockRows * ds_.row_size() ? Flush() : Status::Ok();
  }
  Status Flush() {
    Status s = ds_.Append(buf_.data(), buf_.size() / ds_.row_size());
    buf_.clear();
    return s;
  }

 private:
  GrowingDataset ds_;
  std::vector<T> buf_;
};

struct HandColumns {
  Column<uint8_t> present, contacts;
  Column<double> palm_pos, palm_quat, joint_pos;
};

struct DemoColumns {
  HandColumns hands[2];  // left, right
  Column<double> part_pos, part_quat, time_s, actions, rewards;
  Column<uint8_t> grasped_by, dones;
  Column<int64_t> tick;
};

#define DEMOCAP_ASSIGN_COLUMN(lhs, expr) \
  do {                                   \
    auto r_ = (expr);                    \
    if (!r_.ok()) return r_.status();    \
    lhs = std::move(r_).value();         \
  } while (0)

uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

}  // namespace

std::vector<bool> ValidSplit(const std::vector<std::string>& ids, double fraction, uint64_t seed) {
  std::vector<size_t> order(ids.size());
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](size_t i) {
    return std::pair(Fnv1a(std::to_string(seed) + ":" + ids[i]), ids[i]);
  };
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  std::vector<bool> valid(ids.size(), false);
  const size_t n = static_cast<size_t>(std::floor(static_cast<double>(ids.size()) * fraction));
  for (size_t k = 0; k < n && k < order.size(); ++k) valid[order[k]] = true;
  return valid;
}

struct Hdf5DatasetWriter::Impl {
  std::unique_lock<std::mutex> lock{internal::Hdf5Mutex()};  // first: released last
  Hdf5Options options;
  democap::v1::Assembly assembly;
  std::unique_ptr<ObsRowMaker> maker;
  ObsRow row;
  Hid file, data;
  std::vector<std::string> demo_names, session_ids, complete;
  int64_t total = 0;
  // The demo being written.
  Hid demo, obs;
  std::unique_ptr<DemoColumns> cols;
  int64_t samples = 0;
  int64_t last_assembled_tick = -1;
  std::map<int64_t, int> assembled_at;                                 // tick -> ASSEMBLED events
  double hold[2][7] = {{0, 0, 0, 1, 0, 0, 0}, {0, 0, 0, 1, 0, 0, 0}};  // last palm pose per hand
  bool have_previous = false;

  Status OpenColumns(int deflate);
  Status WriteAction();
};

Status Hdf5DatasetWriter::Impl::OpenColumns(int deflate) {
  cols = std::make_unique<DemoColumns>();
  const hsize_t P = static_cast<hsize_t>(assembly.instances_size());
  const char* side_names[2] = {"left", "right"};
  for (int h = 0; h < 2; ++h) {
    HandColumns& c = cols->hands[h];
    const std::string p = side_names[h];
    DEMOCAP_ASSIGN_COLUMN(c.present,
                          Column<uint8_t>::Create(obs.get(), p + "_present", {}, deflate));
    DEMOCAP_ASSIGN_COLUMN(c.palm_pos,
                          Column<double>::Create(obs.get(), p + "_palm_pos", {3}, deflate));
    DEMOCAP_ASSIGN_COLUMN(c.palm_quat,
                          Column<double>::Create(obs.get(), p + "_palm_quat", {4}, deflate));
    DEMOCAP_ASSIGN_COLUMN(c.joint_pos,
                          Column<double>::Create(obs.get(), p + "_joint_pos",
                                                 {kDigits, kJointsPerDigit, 3}, deflate));
    DEMOCAP_ASSIGN_COLUMN(
        c.contacts, Column<uint8_t>::Create(obs.get(), p + "_contacts", {kContactSlots}, deflate));
  }
  if (P > 0) {  // a zero-length chunk dimension is invalid: no part datasets
    DEMOCAP_ASSIGN_COLUMN(cols->part_pos,
                          Column<double>::Create(obs.get(), "part_pos", {P, 3}, deflate));
    DEMOCAP_ASSIGN_COLUMN(cols->part_quat,
                          Column<double>::Create(obs.get(), "part_quat", {P, 4}, deflate));
    DEMOCAP_ASSIGN_COLUMN(cols->grasped_by,
                          Column<uint8_t>::Create(obs.get(), "grasped_by", {P}, deflate));
  }
  DEMOCAP_ASSIGN_COLUMN(cols->time_s, Column<double>::Create(obs.get(), "time_s", {}, deflate));
  DEMOCAP_ASSIGN_COLUMN(cols->tick, Column<int64_t>::Create(obs.get(), "tick", {}, deflate));
  DEMOCAP_ASSIGN_COLUMN(cols->actions,
                        Column<double>::Create(demo.get(), "actions", {14}, deflate));
  DEMOCAP_ASSIGN_COLUMN(cols->rewards, Column<double>::Create(demo.get(), "rewards", {}, deflate));
  DEMOCAP_ASSIGN_COLUMN(cols->dones, Column<uint8_t>::Create(demo.get(), "dones", {}, deflate));
  return Status::Ok();
}

// The action of the previous frame: this frame's palm poses (hold[]), both hands.
Status Hdf5DatasetWriter::Impl::WriteAction() {
  double a[14];
  std::copy(hold[0], hold[0] + 7, a);
  std::copy(hold[1], hold[1] + 7, a + 7);
  return cols->actions.Row(a);
}

Hdf5DatasetWriter::Hdf5DatasetWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Hdf5DatasetWriter::~Hdf5DatasetWriter() = default;

int Hdf5DatasetWriter::demos() const { return static_cast<int>(impl_->demo_names.size()); }
int64_t Hdf5DatasetWriter::samples() const { return impl_->total; }

Result<std::unique_ptr<Hdf5DatasetWriter>> Hdf5DatasetWriter::Create(
    const std::string& path, const democap::v1::Assembly& assembly, const Hdf5Options& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->assembly = assembly;
  impl->maker = std::make_unique<ObsRowMaker>(assembly);
  auto file = internal::CreateFile(path);
  if (!file.ok()) return file.status();
  impl->file = std::move(file).value();
  auto data = internal::CreateGroup(impl->file.get(), "data");
  if (!data.ok()) return data.status();
  impl->data = std::move(data).value();
  return std::unique_ptr<Hdf5DatasetWriter>(new Hdf5DatasetWriter(std::move(impl)));
}

Status Hdf5DatasetWriter::BeginDemo(const democap::v1::Session& session,
                                    const std::vector<democap::v1::Event>& events) {
  Impl& m = *impl_;
  DEMOCAP_CHECK(m.cols == nullptr)
      << "BeginDemo of session " << session.id() << " before EndDemo of the previous one";
  const std::string name = "demo_" + std::to_string(m.demo_names.size());
  auto demo = internal::CreateGroup(m.data.get(), name);
  if (!demo.ok()) return demo.status();
  m.demo = std::move(demo).value();
  auto obs = internal::CreateGroup(m.demo.get(), "obs");
  if (!obs.ok()) return obs.status();
  m.obs = std::move(obs).value();
  DEMOCAP_RETURN_IF_ERROR(m.OpenColumns(m.options.deflate_level));
  m.samples = 0;
  m.last_assembled_tick = -1;
  m.assembled_at.clear();
  m.have_previous = false;
  for (auto& h : m.hold) std::copy_n(std::array<double, 7>{0, 0, 0, 1, 0, 0, 0}.begin(), 7, h);
  std::set<std::string> mates;
  for (const auto& e : events)
    if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) {
      ++m.assembled_at[e.tick()];
      m.last_assembled_tick = std::max(m.last_assembled_tick, e.tick());
      mates.insert(e.mate());
    }
  bool complete = m.assembly.mates_size() > 0;
  for (const auto& mate : m.assembly.mates()) complete = complete && mates.count(mate) > 0;
  m.demo_names.push_back(name);
  m.session_ids.push_back(session.id());
  if (complete) m.complete.push_back(name);
  const hid_t g = m.demo.get();
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(g, "session_id", session.id()));
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(g, "name", session.name()));
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(g, "operator", session.operator_()));
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(g, "assembly", session.assembly()));
  DEMOCAP_RETURN_IF_ERROR(
      internal::SetAttribute(g, "assembly_content_hash", m.assembly.content_hash()));
  DEMOCAP_RETURN_IF_ERROR(
      internal::SetAttribute(g, "captured_assembly_hash", session.assembly_hash()));
  DEMOCAP_RETURN_IF_ERROR(
      internal::SetAttribute(g, "mates_assembled", static_cast<int64_t>(mates.size())));
  return internal::SetAttribute(g, "complete", static_cast<int64_t>(complete));
}

Status Hdf5DatasetWriter::AddFrame(const democap::v1::Frame& f) {
  Impl& m = *impl_;
  DemoColumns& c = *m.cols;
  ObsRow& r = m.row;
  m.maker->Fill(f, &r);
  for (int h = 0; h < 2; ++h) {
    const ObsRow::Hand& hand = r.hands[h];
    if (hand.present) {
      std::copy(hand.palm_pos, hand.palm_pos + 3, m.hold[h]);
      std::copy(hand.palm_quat, hand.palm_quat + 4, m.hold[h] + 3);
    }
    HandColumns& hc = c.hands[h];
    DEMOCAP_RETURN_IF_ERROR(hc.present.Row(&hand.present));
    DEMOCAP_RETURN_IF_ERROR(hc.palm_pos.Row(hand.palm_pos));
    DEMOCAP_RETURN_IF_ERROR(hc.palm_quat.Row(hand.palm_quat));
    DEMOCAP_RETURN_IF_ERROR(hc.joint_pos.Row(hand.joint_pos));
    DEMOCAP_RETURN_IF_ERROR(hc.contacts.Row(hand.contacts));
  }
  if (!r.grasped_by.empty()) {
    DEMOCAP_RETURN_IF_ERROR(c.part_pos.Row(r.part_pos.data()));
    DEMOCAP_RETURN_IF_ERROR(c.part_quat.Row(r.part_quat.data()));
    DEMOCAP_RETURN_IF_ERROR(c.grasped_by.Row(r.grasped_by.data()));
  }
  const int64_t tick = r.tick;
  DEMOCAP_RETURN_IF_ERROR(c.time_s.Row(&r.time_s));
  DEMOCAP_RETURN_IF_ERROR(c.tick.Row(&tick));
  auto at = m.assembled_at.find(tick);
  const double reward = at == m.assembled_at.end() ? 0.0 : at->second;
  const uint8_t done = m.last_assembled_tick >= 0 && tick >= m.last_assembled_tick;
  DEMOCAP_RETURN_IF_ERROR(c.rewards.Row(&reward));
  DEMOCAP_RETURN_IF_ERROR(c.dones.Row(&done));
  if (m.have_previous) DEMOCAP_RETURN_IF_ERROR(m.WriteAction());
  m.have_previous = true;
  ++m.samples;
  return Status::Ok();
}

Status Hdf5DatasetWriter::EndDemo() {
  Impl& m = *impl_;
  DemoColumns& c = *m.cols;
  if (m.have_previous) DEMOCAP_RETURN_IF_ERROR(m.WriteAction());  // the last frame holds
  for (HandColumns* h : {&c.hands[0], &c.hands[1]}) {
    DEMOCAP_RETURN_IF_ERROR(h->present.Flush());
    DEMOCAP_RETURN_IF_ERROR(h->contacts.Flush());
    DEMOCAP_RETURN_IF_ERROR(h->palm_pos.Flush());
    DEMOCAP_RETURN_IF_ERROR(h->palm_quat.Flush());
    DEMOCAP_RETURN_IF_ERROR(h->joint_pos.Flush());
  }
  for (Column<double>* d : {&c.part_pos, &c.part_quat, &c.time_s, &c.actions, &c.rewards})
    DEMOCAP_RETURN_IF_ERROR(d->Flush());
  DEMOCAP_RETURN_IF_ERROR(c.grasped_by.Flush());
  DEMOCAP_RETURN_IF_ERROR(c.dones.Flush());
  DEMOCAP_RETURN_IF_ERROR(c.tick.Flush());
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(m.demo.get(), "num_samples", m.samples));
  m.total += m.samples;
  m.cols.reset();
  m.obs.Reset();
  m.demo.Reset();
  return Status::Ok();
}

Status Hdf5DatasetWriter::Finish() {
  Impl& m = *impl_;
  nlohmann::json mates = nlohmann::json::array(), parts = nlohmann::json::array();
  for (const auto& mi : m.assembly.mate_info())
    mates.push_back({{"name", mi.name()},
                     {"part_a", mi.part_a()},
                     {"part_b", mi.part_b()},
                     {"theta1_deg", mi.theta1_deg()},
                     {"theta2_deg", mi.theta2_deg()},
                     {"radius_m", mi.radius_m()},
                     {"threaded", mi.threaded()}});
  for (const auto& inst : m.assembly.instances()) parts.push_back(inst.name());
  const nlohmann::json env = {
      {"env_name", "democap:" + m.assembly.name()},
      {"type", "democap"},
      {"env_kwargs",
       {{"assembly", m.assembly.name()},
        {"assembly_content_hash", m.assembly.content_hash()},
        {"tick_rate_hz", kTickRateHz},
        {"grasp_hysteresis_frames", kGraspHysteresisFrames},
        {"parts", parts},
        {"mates", mates},
        {"frame", "world: metres, right-handed, y up; quaternions w, x, y, z"}}}};
  const hid_t d = m.data.get();
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(d, "total", m.total));
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(d, "env_args", env.dump()));
  DEMOCAP_RETURN_IF_ERROR(internal::SetAttribute(d, "part_names", parts.dump()));
  auto mask = internal::CreateGroup(m.file.get(), "mask");
  if (!mask.ok()) return mask.status();
  const auto valid = ValidSplit(m.session_ids, m.options.valid_fraction, m.options.split_seed);
  std::vector<std::string> train_names, valid_names;
  for (size_t i = 0; i < valid.size(); ++i)
    (valid[i] ? valid_names : train_names).push_back(m.demo_names[i]);
  DEMOCAP_RETURN_IF_ERROR(internal::WriteStrings(mask->get(), "complete", m.complete));
  DEMOCAP_RETURN_IF_ERROR(internal::WriteStrings(mask->get(), "train", train_names));
  DEMOCAP_RETURN_IF_ERROR(internal::WriteStrings(mask->get(), "valid", valid_names));
  mask->Reset();
  m.data.Reset();
  if (H5Fclose(m.file.Release()) < 0) return internal::Hdf5Error("closing the HDF5 file");
  return Status::Ok();
}

}  // namespace democap::exporter
