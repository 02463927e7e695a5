// Internal to server/export: a thin RAII layer over the HDF5 C API (libhdf5,
// Debian's libhdf5-dev), just what the dataset writer needs: groups,
// attributes, fixed-length string datasets, and datasets that grow along
// their first axis in chunked, shuffled, deflate-compressed blocks.
//
// Not thread-safe: Debian's serial libhdf5 is not built thread-safe, so every
// call into this layer, from any thread, must hold Hdf5Mutex().
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "server/common/status.h"

namespace democap::exporter::internal {

std::mutex& Hdf5Mutex();

// Owns one hid_t, closed with H5Idec_ref.
class Hid {
 public:
  Hid() = default;
  explicit Hid(hid_t id) : id_(id) {}
  ~Hid() { Reset(); }
  Hid(Hid&& o) noexcept : id_(o.id_) { o.id_ = H5I_INVALID_HID; }
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) Reset(), id_ = o.id_, o.id_ = H5I_INVALID_HID;
    return *this;
  }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  void Reset();
  // Gives up ownership without closing (after an explicit H5Fclose, say).
  hid_t Release() {
    hid_t id = id_;
    id_ = H5I_INVALID_HID;
    return id;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

// An IoError naming `what` and the innermost message of libhdf5's error stack.
Status Hdf5Error(const std::string& what);

Result<Hid> CreateFile(const std::string& path);
Result<Hid> CreateGroup(hid_t parent, const std::string& name);

Status SetAttribute(hid_t obj, const std::string& name, const std::string& utf8);
Status SetAttribute(hid_t obj, const std::string& name, int64_t value);
// A 1-D fixed-length string dataset (robomimic's mask/ keys, np.array(..., dtype="S")).
Status WriteStrings(hid_t parent, const std::string& name, const std::vector<std::string>& v);

// A dataset of shape (N, inner...) whose N grows by Append; chunked along N.
class GrowingDataset {
 public:
  // `type` a native type (H5T_NATIVE_DOUBLE, H5T_NATIVE_UINT8, ...); deflate level 1..9.
  static Result<GrowingDataset> Create(hid_t parent, const std::string& name, hid_t type,
                                       std::vector<hsize_t> inner, hsize_t chunk_rows,
                                       int deflate_level);
  // Appends `rows` rows of row_size() elements each from `data`.
  Status Append(const void* data, hsize_t rows);
  hsize_t row_size() const { return row_size_; }
  hsize_t rows() const { return rows_; }
  const std::string& name() const { return name_; }

 private:
  Hid dataset_;
  hid_t type_ = H5I_INVALID_HID;  // a predefined native type, never closed
  std::vector<hsize_t> inner_;
  hsize_t row_size_ = 1, rows_ = 0;
  std::string name_;
};

}  // namespace democap::exporter::internal
