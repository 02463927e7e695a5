add_subdirectory(common)
foreach(module geometry assembly analysis robot core scene catalog export rpc)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
# Workcell specs and robot program emitters (their own file: server/robot/program.cmake).
include(robot/program.cmake)
