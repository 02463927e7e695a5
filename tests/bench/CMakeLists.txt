include(${CMAKE_CURRENT_SOURCE_DIR}/storage.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/core.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/geometry.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/scene.cmake OPTIONAL)
