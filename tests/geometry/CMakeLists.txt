foreach(test mesh mass_properties sample_elimination point_collider point_collider_cache)
  democap_test(geometry_${test}_test
    SOURCES ${test}_test.cc
    DEPS democap_geometry
    LABELS geometry)
endforeach()
