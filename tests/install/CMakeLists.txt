# `cmake --install` of this build into a temporary prefix, and the installed
# server started the way deploy/democap-server.service starts it (needs the
# full build: the web assets come from democap_web_assets' npm folder).
add_test(NAME install_server
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install_server PROPERTIES LABELS install TIMEOUT 120)
