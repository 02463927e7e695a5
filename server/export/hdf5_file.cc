#include "server/export/hdf5_file.h"

#include <algorithm>
#include <cstring>

namespace democap::exporter::internal {
namespace {

// libhdf5 prints its error stack to stderr by default; we report it instead.
void SilenceOnce() {
  static const bool silenced = (H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr), true);
  (void)silenced;
}

herr_t InnermostMessage(unsigned n, const H5E_error2_t* err, void* out) {
  if (n == 0 && err->desc != nullptr) *static_cast<std::string*>(out) = err->desc;
  return 0;
}

}  // namespace

std::mutex& Hdf5Mutex() {
  static std::mutex mu;
  return mu;
}

void Hid::Reset() {
  if (id_ >= 0) H5Idec_ref(id_);
  id_ = H5I_INVALID_HID;
}

Status Hdf5Error(const std::string& what) {
  std::string cause;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, InnermostMessage, &cause);
  H5Eclear2(H5E_DEFAULT);
  return IoError(what + (cause.empty() ? "" : ": " + cause));
}

Result<Hid> CreateFile(const std::string& path) {
  SilenceOnce();
  Hid f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  if (!f.ok()) return Hdf5Error("cannot create HDF5 file '" + path + "'");
  return f;
}

Result<Hid> CreateGroup(hid_t parent, const std::string& name) {
  Hid g(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  if (!g.ok()) return Hdf5Error("group " + name);
  return g;
}

Status SetAttribute(hid_t obj, const std::string& name, const std::string& utf8) {
  Hid type(H5Tcopy(H5T_C_S1));
  if (!type.ok() || H5Tset_size(type.get(), H5T_VARIABLE) < 0 ||
      H5Tset_cset(type.get(), H5T_CSET_UTF8) < 0)
    return Hdf5Error("string type of attribute " + name);
  Hid space(H5Screate(H5S_SCALAR));
  Hid attr(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
  const char* p = utf8.c_str();
  if (!attr.ok() || H5Awrite(attr.get(), type.get(), &p) < 0) return Hdf5Error("attribute " + name);
  return Status::Ok();
}

Status SetAttribute(hid_t obj, const std::string& name, int64_t value) {
  Hid space(H5Screate(H5S_SCALAR));
  Hid attr(H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.ok() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0)
    return Hdf5Error("attribute " + name);
  return Status::Ok();
}

Status WriteStrings(hid_t parent, const std::string& name, const std::vector<std::string>& v) {
  size_t width = 1;
  for (const auto& s : v) width = std::max(width, s.size());
  std::vector<char> buf(width * v.size(), '\0');
  for (size_t i = 0; i < v.size(); ++i) std::memcpy(&buf[i * width], v[i].data(), v[i].size());
  Hid type(H5Tcopy(H5T_C_S1));
  if (!type.ok() || H5Tset_size(type.get(), width) < 0 ||
      H5Tset_strpad(type.get(), H5T_STR_NULLPAD) < 0)
    return Hdf5Error("string type of " + name);
  const hsize_t dims[1] = {v.size()};
  Hid space(H5Screate_simple(1, dims, nullptr));
  Hid ds(H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT,
                    H5P_DEFAULT));
  if (!ds.ok()) return Hdf5Error("dataset " + name);
  if (!v.empty() && H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
    return Hdf5Error("writing " + name);
  return Status::Ok();
}

Result<GrowingDataset> GrowingDataset::Create(hid_t parent, const std::string& name, hid_t type,
                                              std::vector<hsize_t> inner, hsize_t chunk_rows,
                                              int deflate_level) {
  GrowingDataset d;
  d.type_ = type;
  d.inner_ = std::move(inner);
  d.name_ = name;
  for (hsize_t n : d.inner_) d.row_size_ *= n;
  std::vector<hsize_t> dims{0}, max{H5S_UNLIMITED}, chunk{chunk_rows};
  for (hsize_t n : d.inner_) dims.push_back(n), max.push_back(n), chunk.push_back(n);
  const int rank = static_cast<int>(dims.size());
  Hid space(H5Screate_simple(rank, dims.data(), max.data()));
  Hid dcpl(H5Pcreate(H5P_DATASET_CREATE));
  if (!space.ok() || !dcpl.ok() || H5Pset_chunk(dcpl.get(), rank, chunk.data()) < 0 ||
      H5Pset_shuffle(dcpl.get()) < 0 ||
      H5Pset_deflate(dcpl.get(), static_cast<unsigned>(deflate_level)) < 0)
    return Hdf5Error("layout of dataset " + name);
  d.dataset_ = Hid(
      H5Dcreate2(parent, name.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
  if (!d.dataset_.ok()) return Hdf5Error("dataset " + name);
  return d;
}

Status GrowingDataset::Append(const void* data, hsize_t rows) {
  if (rows == 0) return Status::Ok();
  std::vector<hsize_t> dims{rows_ + rows}, start{rows_}, count{rows};
  for (hsize_t n : inner_) dims.push_back(n), start.push_back(0), count.push_back(n);
  if (H5Dset_extent(dataset_.get(), dims.data()) < 0) return Hdf5Error("extending " + name_);
  Hid file_space(H5Dget_space(dataset_.get()));
  const int rank = static_cast<int>(count.size());
  Hid mem_space(H5Screate_simple(rank, count.data(), nullptr));
  if (!file_space.ok() ||
      H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                          nullptr) < 0 ||
      H5Dwrite(dataset_.get(), type_, mem_space.get(), file_space.get(), H5P_DEFAULT, data) < 0)
    return Hdf5Error("writing " + name_);
  rows_ += rows;
  return Status::Ok();
}

}  // namespace democap::exporter::internal
