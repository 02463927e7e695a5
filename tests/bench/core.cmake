add_executable(democap-loadgen loadgen.cc replay_load.cc)
target_link_libraries(democap-loadgen PRIVATE democap_rpc democap_leap)
target_compile_definitions(democap-loadgen PRIVATE DEMOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
democap_warnings(democap-loadgen)
