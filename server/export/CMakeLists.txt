# democap_export: stored sessions as robomimic-layout HDF5 datasets (hdf5_dataset.h).
# libhdf5 through pkg-config (Debian's libhdf5-dev ships hdf5.pc): CMake's
# FindHDF5 try-compiles a C file, and the project enables only CXX.
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
democap_library(democap_export
  SOURCES hdf5_dataset.cc hdf5_file.cc obs_row.cc
  DEPS democap_proto democap_common PkgConfig::HDF5 nlohmann_json::nlohmann_json)
