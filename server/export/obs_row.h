// One frame's observation values, in the layout of the HDF5 export's
// data/demo_N/obs/ datasets (docs/hdf5.md) and of GetFrameArrays' columns:
// the one place a Frame becomes numbers, so both agree by construction.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "democap/v1/scene.pb.h"
#include "democap/v1/session.pb.h"

namespace democap::exporter {

inline constexpr int kContactSlots = 6;  // Finger enum: thumb, index, middle, ring, pinky, palm
inline constexpr int kDigits = 5, kJointsPerDigit = 5;

struct ObsRow {
  struct Hand {
    uint8_t present = 0;
    double palm_pos[3];                               // m, world; NaN when absent
    double palm_quat[4];                              // w, x, y, z; NaN when absent
    double joint_pos[kDigits * kJointsPerDigit * 3];  // per digit: metacarpal prev, 4 next joints
    uint8_t contacts[kContactSlots];
  } hands[2];                               // left, right
  std::vector<double> part_pos, part_quat;  // P*3, P*4; NaN for a part not in the frame
  std::vector<uint8_t> grasped_by;          // P, GraspHolder
  double time_s = 0;
  int64_t tick = 0;
};

// Maps frames of one assembly to rows; parts in the assembly's instance order.
class ObsRowMaker {
 public:
  explicit ObsRowMaker(const democap::v1::Assembly& assembly);
  void Fill(const democap::v1::Frame& frame, ObsRow* row) const;
  const std::vector<std::string>& part_names() const { return part_names_; }

 private:
  std::vector<std::string> part_names_;
  std::map<std::string, int> part_index_;
};

// Rows as raw little-endian columns keyed by the obs/ dataset names, each
// row-major over (rows, inner...): GetFrameArrays' payload.
class ObsColumns {
 public:
  explicit ObsColumns(size_t parts) : parts_(parts) {}
  void Append(const ObsRow& row);
  int64_t rows() const { return rows_; }
  // The columns so far; starts a new, empty block.
  std::map<std::string, std::string> Take();

 private:
  size_t parts_;
  int64_t rows_ = 0;
  std::map<std::string, std::string> columns_;
};

}  // namespace democap::exporter
