# libFuzzer targets (docs/security.md "Fuzzing"): built only with
# DEMOCAP_FUZZ=ON in a clang build folder of its own, where every library is
# compiled with ASan + UBSan and libFuzzer's coverage (sanitizers.cmake).
# Each target <name>_fuzz has a seed corpus in corpus/<name>/ (from the project's own
# catalog, workcells, Leap recordings and page requests) and a ctest that runs
# it once over those seeds and the regression inputs in regressions/<name>/
# (every crash found, kept). `tests/fuzz/run.sh` fuzzes them for a time.
function(democap_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE DEMOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  democap_warnings(${name})
  string(REGEX REPLACE "_fuzz$" "" short ${name})
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${short})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${short})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${short})
  endif()
  # -runs=0 with folders: each input once, no fuzzing; fails on a finding.
  add_test(NAME ${name}_seeds COMMAND ${name} -runs=0 ${inputs})
  set_tests_properties(${name}_seeds PROPERTIES LABELS fuzz TIMEOUT 120)
endfunction()

democap_fuzzer(leap_json_fuzz SOURCES leap_json_fuzz.cc DEPS democap_leap)
democap_fuzzer(hand_frame_fuzz SOURCES hand_frame_fuzz.cc DEPS democap_core)
democap_fuzzer(assembly_spec_fuzz SOURCES assembly_spec_fuzz.cc DEPS democap_scene)
# The workcell loader's own sources rather than democap_workcells, whose
# democap_robot (planners, OMPL, FCL) BuildWorkcellModel never reaches: the
# target builds in a fraction of the time.
set(robot ${PROJECT_SOURCE_DIR}/server/robot)
democap_fuzzer(workcell_spec_fuzz
  SOURCES workcell_spec_fuzz.cc ${robot}/workcell_spec.cc ${robot}/workcell_loader.cc
          ${robot}/kinematics.cc ${PROJECT_SOURCE_DIR}/server/core/transforms.cc
  DEPS democap_proto democap_geometry spdlog::spdlog Eigen3::Eigen urdfdom::urdfdom_model
       ${orocos_kdl_LIBRARIES})
target_include_directories(workcell_spec_fuzz SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
democap_fuzzer(web_request_fuzz SOURCES web_request_fuzz.cc DEPS democap_web)
democap_fuzzer(flags_fuzz SOURCES flags_fuzz.cc DEPS democap_common)

# Writes corpus/hand_frame/ from corpus/leap_json/ (each converted frame's
# bytes): `make_hand_frame_seeds tests/fuzz/corpus`.
add_executable(make_hand_frame_seeds make_hand_frame_seeds.cc)
target_link_libraries(make_hand_frame_seeds PRIVATE democap_leap)
democap_warnings(make_hand_frame_seeds)
