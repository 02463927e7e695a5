# The demo assemblies' mesh generator. The assembly folders beside this file
# are data, read at run time by the server (--catalog server/catalog).
democap_library(democap_catalog
  SOURCES tools/solids.cc tools/catalog_meshes.cc
  DEPS democap_geometry Eigen3::Eigen)

add_executable(democap-make-catalog tools/make_catalog.cc)
target_link_libraries(democap-make-catalog PRIVATE democap_catalog democap_geometry)
democap_warnings(democap-make-catalog)

# Installed as <prefix>/share/democap/catalog, where an installed
# democap-server looks by default: every folder holding an assembly.textproto,
# whole (the file and its meshes).
file(GLOB assembly_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/assembly.textproto)
foreach(file ${assembly_files})
  get_filename_component(dir ${file} DIRECTORY)
  install(DIRECTORY ${dir} DESTINATION share/democap/catalog)
endforeach()
