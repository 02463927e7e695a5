democap_library(democap_geometry
  SOURCES
    mesh.cc
    mass_properties.cc
    mesh_bvh.cc
    sample_elimination.cc
    point_collider.cc
    point_collider_cache.cc
  DEPS democap_common Eigen3::Eigen assimp::assimp PkgConfig::BULLET Threads::Threads)
