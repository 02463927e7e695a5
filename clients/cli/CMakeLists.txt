democap_library(democap_cli_lib
  SOURCES cli_common.cc session_cmd.cc track_cmd.cc record_cmd.cc view_cmd.cc export_cmd.cc resim_cmd.cc assembly_cmd.cc plan_cmd.cc robot_cmd.cc
  DEPS democap_proto democap_common democap_robot_emit democap_leap democap_synthetic democap_web gRPC::grpc++)

add_executable(democap main.cc)
target_link_libraries(democap PRIVATE democap_cli_lib)
democap_warnings(democap)
add_dependencies(democap democap_web_assets)
install(TARGETS democap RUNTIME DESTINATION bin)
