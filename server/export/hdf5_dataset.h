// democap::exporter: stored demonstrations as one robomimic-layout HDF5
// dataset (docs/hdf5.md lists every dataset with shape, dtype, unit, frame).
//
//   data/                attrs total, env_args (JSON), part_names (JSON)
//   data/demo_N/         attrs num_samples, session_id, operator, assembly, ...
//   data/demo_N/obs/*    per frame: hands' palm poses and joints, contacts, parts, time
//   data/demo_N/actions  per frame: the next frame's palm poses (hold when a hand is absent)
//   data/demo_N/rewards, dones   from the session's ASSEMBLED events
//   mask/complete, mask/train, mask/valid   robomimic filter keys (demo names)
//
// Frames are fed one at a time and written in blocks of kBlockRows rows, so a
// writer holds one block per dataset, never a whole session. Every call
// returns a Status naming the dataset and libhdf5's cause; after an error the
// file is unusable (the caller deletes it). Calls into libhdf5 must hold
// internal::Hdf5Mutex() (hdf5_file.h): Create takes it for the writer's life.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "democap/v1/scene.pb.h"
#include "democap/v1/session.pb.h"
#include "server/common/status.h"

namespace democap::exporter {

inline constexpr int kBlockRows = 1024;  // also the chunk length along the frame axis
inline constexpr int kTickRateHz = 50;   // DESIGN.md: fixed 50 Hz tick

struct Hdf5Options {
  double valid_fraction = 0.1;  // floor(N * f) demos go to mask/valid
  uint64_t split_seed = 0;
  int deflate_level = 4;
};

// True for the demo a seeded split puts in mask/valid: the floor(n * fraction)
// session ids with the smallest FNV-1a hash of "seed:id" (ties by id), so the
// split depends on the seed and the set of ids, not on their order.
std::vector<bool> ValidSplit(const std::vector<std::string>& session_ids, double fraction,
                             uint64_t seed);

class Hdf5DatasetWriter {
 public:
  // Creates (truncates) `path` for demonstrations of `assembly` (its instances
  // fix the part axis of obs/part_*). Locks Hdf5Mutex() until destruction.
  static Result<std::unique_ptr<Hdf5DatasetWriter>> Create(const std::string& path,
                                                           const democap::v1::Assembly& assembly,
                                                           const Hdf5Options& options);
  ~Hdf5DatasetWriter();
  Hdf5DatasetWriter(const Hdf5DatasetWriter&) = delete;
  Hdf5DatasetWriter& operator=(const Hdf5DatasetWriter&) = delete;

  // Starts data/demo_<index>; `events` are the session's stored events (their
  // ASSEMBLED ticks give rewards and dones). One demo at a time.
  Status BeginDemo(const democap::v1::Session& session,
                   const std::vector<democap::v1::Event>& events);
  // Frames in tick order.
  Status AddFrame(const democap::v1::Frame& frame);
  Status EndDemo();
  // Writes the data/ attributes and mask/ keys and closes the file.
  Status Finish();

  int demos() const;
  int64_t samples() const;

 private:
  struct Impl;
  explicit Hdf5DatasetWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace democap::exporter
