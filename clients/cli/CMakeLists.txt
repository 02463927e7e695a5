democap_library(democap_cli_lib
  SOURCES cli_common.cc session_cmd.cc track_cmd.cc record_cmd.cc view_cmd.cc export_cmd.cc export_hdf5_cmd.cc resim_cmd.cc events_cmd.cc assembly_cmd.cc plan_cmd.cc robot_cmd.cc audit_cmd.cc sync_cmd.cc server_cmd.cc
  DEPS democap_proto democap_common democap_proto_json democap_client_common democap_robot_emit democap_leap democap_synthetic democap_web democap_storage gRPC::grpc++)

add_executable(democap main.cc)
target_link_libraries(democap PRIVATE democap_cli_lib)
target_compile_definitions(democap PRIVATE DEMOCAP_VERSION="${PROJECT_VERSION}")
democap_warnings(democap)
# `democap view --web` serves build/clients/web/www (democap_web_assets, in
# the default build): no dependency, so that `--target democap` (deploy/demo.sh)
# runs no npm.
install(TARGETS democap RUNTIME DESTINATION bin)
