#include "server/export/obs_row.h"

#include <algorithm>
#include <iterator>
#include <limits>

namespace democap::exporter {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <typename T>
void Put(std::string* column, const T* v, size_t n) {
  column->append(reinterpret_cast<const char*>(v), n * sizeof(T));
}

}  // namespace

ObsRowMaker::ObsRowMaker(const democap::v1::Assembly& assembly) {
  for (const auto& inst : assembly.instances()) {
    part_index_[inst.name()] = static_cast<int>(part_names_.size());
    part_names_.push_back(inst.name());
  }
}

void ObsRowMaker::Fill(const democap::v1::Frame& f, ObsRow* row) const {
  for (int h = 0; h < 2; ++h) {
    const auto side = h == 0 ? democap::v1::HAND_SIDE_LEFT : democap::v1::HAND_SIDE_RIGHT;
    ObsRow::Hand& out = row->hands[h];
    std::fill(std::begin(out.palm_pos), std::end(out.palm_pos), kNaN);
    std::fill(std::begin(out.palm_quat), std::end(out.palm_quat), kNaN);
    std::fill(std::begin(out.joint_pos), std::end(out.joint_pos), kNaN);
    std::fill(std::begin(out.contacts), std::end(out.contacts), 0);
    out.present = 0;
    const democap::v1::HandState* hs = nullptr;
    for (const auto& s : f.hands())
      if (s.hand().side() == side) hs = &s;
    if (hs == nullptr) continue;
    out.present = 1;
    const auto& hand = hs->hand();
    const auto& p = hand.palm_position_m();
    const auto& q = hand.palm_orientation();
    out.palm_pos[0] = p.x(), out.palm_pos[1] = p.y(), out.palm_pos[2] = p.z();
    out.palm_quat[0] = q.w(), out.palm_quat[1] = q.x(), out.palm_quat[2] = q.y(),
    out.palm_quat[3] = q.z();
    for (int d = 0; d < std::min(kDigits, hand.digits_size()); ++d) {
      const auto& digit = hand.digits(d);
      double* j = out.joint_pos + d * kJointsPerDigit * 3;
      auto put = [&](int k, const democap::v1::Vec3& v) {
        j[k * 3] = v.x(), j[k * 3 + 1] = v.y(), j[k * 3 + 2] = v.z();
      };
      if (digit.bones_size() > 0) put(0, digit.bones(0).prev_joint_m());
      for (int b = 0; b < std::min(4, digit.bones_size()); ++b)
        put(b + 1, digit.bones(b).next_joint_m());
    }
    for (const auto& fc : hs->contacts())
      if (fc.finger() >= 0 && fc.finger() < kContactSlots && fc.parts_size() > 0)
        out.contacts[fc.finger()] = 1;
  }
  const size_t P = part_names_.size();
  row->part_pos.assign(P * 3, kNaN);
  row->part_quat.assign(P * 4, kNaN);
  row->grasped_by.assign(P, 0);
  for (const auto& part : f.parts()) {
    auto it = part_index_.find(part.instance());
    if (it == part_index_.end()) continue;
    const size_t i = static_cast<size_t>(it->second);
    const auto& p = part.pose().position_m();
    const auto& q = part.pose().orientation();
    double* pp = &row->part_pos[i * 3];
    double* pq = &row->part_quat[i * 4];
    pp[0] = p.x(), pp[1] = p.y(), pp[2] = p.z();
    pq[0] = q.w(), pq[1] = q.x(), pq[2] = q.y(), pq[3] = q.z();
    row->grasped_by[i] = static_cast<uint8_t>(part.grasped_by());
  }
  row->time_s = static_cast<double>(f.time_us()) / 1e6;
  row->tick = f.tick();
}

void ObsColumns::Append(const ObsRow& row) {
  const char* sides[2] = {"left_", "right_"};
  for (int h = 0; h < 2; ++h) {
    const ObsRow::Hand& hand = row.hands[h];
    const std::string s = sides[h];
    Put(&columns_[s + "present"], &hand.present, 1);
    Put(&columns_[s + "palm_pos"], hand.palm_pos, 3);
    Put(&columns_[s + "palm_quat"], hand.palm_quat, 4);
    Put(&columns_[s + "joint_pos"], hand.joint_pos, std::size(hand.joint_pos));
    Put(&columns_[s + "contacts"], hand.contacts, kContactSlots);
  }
  if (parts_ > 0) {
    Put(&columns_["part_pos"], row.part_pos.data(), row.part_pos.size());
    Put(&columns_["part_quat"], row.part_quat.data(), row.part_quat.size());
    Put(&columns_["grasped_by"], row.grasped_by.data(), row.grasped_by.size());
  }
  Put(&columns_["time_s"], &row.time_s, 1);
  Put(&columns_["tick"], &row.tick, 1);
  ++rows_;
}

std::map<std::string, std::string> ObsColumns::Take() {
  rows_ = 0;
  return std::exchange(columns_, {});
}

}  // namespace democap::exporter
