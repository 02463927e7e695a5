# The web viewer: the bridge library (`democap view --web`) and the page.
democap_library(democap_web
  SOURCES frame_json.cc bridge_api.cc robot_api.cc robot_timeline.cc live_socket.cc page_auth.cc web_bridge.cc
  DEPS democap_auth_tokens OpenSSL::SSL democap_proto democap_common democap_proto_json democap_client_common gRPC::grpc++ Boost::headers nlohmann_json::nlohmann_json Threads::Threads)

# The page's npm packages, pinned by package-lock.json: three.js (served to
# the page) and playwright-core (drives chromium in tests/web). Installed
# into the build tree by `npm ci`, never into the source tree.
set(DEMOCAP_WEB_NPM_DIR ${CMAKE_CURRENT_BINARY_DIR}/npm CACHE INTERNAL "")
set(npm_stamp ${DEMOCAP_WEB_NPM_DIR}/npm-ci.stamp)
add_custom_command(
  OUTPUT ${npm_stamp}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DEMOCAP_WEB_NPM_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${DEMOCAP_WEB_NPM_DIR}
  COMMAND ${DEMOCAP_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${npm_stamp}
  WORKING_DIRECTORY ${DEMOCAP_WEB_NPM_DIR}
  DEPENDS package.json package-lock.json
  COMMENT "npm ci: three.js and playwright-core for the web viewer")

# The served folder in the build tree (`democap` finds it next to itself):
# static/ plus the three.js modules the page imports through its importmap.
set(www ${CMAKE_CURRENT_BINARY_DIR}/www)
set(three ${DEMOCAP_WEB_NPM_DIR}/node_modules/three)
set(three_build_files ${three}/build/three.module.js ${three}/build/three.core.js ${three}/LICENSE)
set(three_addon_files ${three}/examples/jsm/controls/OrbitControls.js)
file(GLOB static_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/static/*)
add_custom_command(
  OUTPUT ${www}/www.stamp
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/static ${www}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${www}/vendor/three/build ${www}/vendor/three/examples/jsm/controls
  COMMAND ${CMAKE_COMMAND} -E copy ${three_build_files} ${www}/vendor/three/build
  COMMAND ${CMAKE_COMMAND} -E copy ${three_addon_files} ${www}/vendor/three/examples/jsm/controls
  COMMAND ${CMAKE_COMMAND} -E touch ${www}/www.stamp
  DEPENDS ${static_files} ${npm_stamp}
  COMMENT "web viewer assets into ${www}")
add_custom_target(democap_web_assets ALL DEPENDS ${www}/www.stamp)

# Installed beside the client: <prefix>/share/democap/web (see WebRootCandidates).
install(DIRECTORY static/ DESTINATION share/democap/web)
install(FILES ${three_build_files} DESTINATION share/democap/web/vendor/three/build)
install(FILES ${three_addon_files} DESTINATION share/democap/web/vendor/three/examples/jsm/controls)
