# The tokens file and its hashes alone: the server's authorizer and the web
# bridge (clients/web, which checks the page's token) both read it.
democap_library(democap_auth_tokens SOURCES auth/tokens.cc DEPS democap_common OpenSSL::Crypto)

democap_library(democap_rpc
  SOURCES capture_server.cc session_service.cc tracker_service.cc viewer_service.cc archive_service.cc
    stored_plan.cc workcell_service.cc robot_run.cc robot_run_scene.cc archive_hdf5.cc archive_arrays.cc
    archive_query.cc
    auth/authorizer.cc audit_service.cc call_limits.cc
  DEPS democap_auth_tokens democap_export democap_core democap_workcells democap_scene democap_analysis democap_proto gRPC::grpc++ gRPC::grpc++_reflection OpenSSL::Crypto)

add_executable(democap-server server_main.cc token_cmd.cc)
target_link_libraries(democap-server PRIVATE democap_rpc)
target_compile_definitions(democap-server PRIVATE DEMOCAP_VERSION="${PROJECT_VERSION}")
democap_warnings(democap-server)
install(TARGETS democap-server RUNTIME DESTINATION bin)
