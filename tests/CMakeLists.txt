# One folder per module under test; bench/ holds the Google Benchmark programs.
foreach(dir common pg storage leap geometry scene catalog assembly analysis robot core e2e synthetic web install python bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# Workcell and robot program tests (their own file: tests/robot/program_tests.cmake).
include(robot/program_tests.cmake)
# libFuzzer targets (DEMOCAP_FUZZ, a clang build folder of its own).
if(DEMOCAP_FUZZ)
  add_subdirectory(fuzz)
endif()
