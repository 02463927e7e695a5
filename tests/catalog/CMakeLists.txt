democap_test(catalog_test
  SOURCES catalog_test.cc
  DEPS democap_catalog democap_scene democap_geometry
  LABELS catalog)
# The test runs the generator itself and compares its output with the
# committed meshes.
add_dependencies(catalog_test democap-make-catalog)
target_compile_definitions(catalog_test PRIVATE
  DEMOCAP_MAKE_CATALOG="$<TARGET_FILE:democap-make-catalog>")
