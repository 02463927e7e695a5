# The web viewer in Debian's chromium (headless, driven by playwright-core)
# and firefox-esr (on Xvfb, driven by puppeteer-core), both from
# clients/web/package.json, against real democap-server processes.
add_executable(web_probe web_probe.cc)
target_link_libraries(web_probe PRIVATE democap_proto gRPC::grpc++)
democap_warnings(web_probe)

find_program(DEMOCAP_NODE node REQUIRED)
find_program(DEMOCAP_CHROMIUM chromium PATHS /usr/bin)
if(NOT DEMOCAP_CHROMIUM)
  message(WARNING "chromium not found: the web tests will fail (deploy/install-deps.sh installs it)")
  set(DEMOCAP_CHROMIUM /usr/bin/chromium)
endif()

find_program(DEMOCAP_FIREFOX firefox-esr PATHS /usr/bin)
if(NOT DEMOCAP_FIREFOX)
  message(WARNING "firefox-esr not found: web_firefox will fail (deploy/install-deps.sh installs it)")
  set(DEMOCAP_FIREFOX /usr/bin/firefox-esr)
endif()

# The robot preview's session (storage layer) and forward kinematics
# (RobotKinematics) for robot.test.mjs.
add_executable(robot_run_fixture robot_run_fixture.cc)
target_link_libraries(robot_run_fixture PRIVATE democap_workcells democap_storage democap_proto)
democap_warnings(robot_run_fixture)

foreach(t viewer bad_input firefox robot follow tls archive_replay)
  add_test(NAME web_${t} COMMAND ${DEMOCAP_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${t}.test.mjs)
  set_tests_properties(web_${t} PROPERTIES LABELS web TIMEOUT 300
    ENVIRONMENT "DEMOCAP_SOURCE_DIR=${PROJECT_SOURCE_DIR};DEMOCAP_BINARY_DIR=${PROJECT_BINARY_DIR};DEMOCAP_NODE_MODULES=${DEMOCAP_WEB_NPM_DIR}/node_modules;DEMOCAP_CHROMIUM=${DEMOCAP_CHROMIUM};DEMOCAP_FIREFOX=${DEMOCAP_FIREFOX}")
endforeach()
# Live timing (50 Hz ticks, the synthetic hands' closed loop) with a browser
# on 2 cores: run alone rather than beside the other suites.
set_tests_properties(web_viewer web_firefox web_follow PROPERTIES RUN_SERIAL TRUE)

democap_test(frame_json_test SOURCES frame_json_test.cc DEPS democap_web LABELS web)

# Both hands holding a part at once (the tutorial cue), open loop.
add_executable(two_hand_pick two_hand_pick.cc)
target_link_libraries(two_hand_pick PRIVATE democap_synthetic gRPC::grpc++)
democap_warnings(two_hand_pick)
democap_test(bridge_api_test SOURCES bridge_api_test.cc DEPS democap_web LABELS web)
democap_test(robot_timeline_test SOURCES robot_timeline_test.cc DEPS democap_web LABELS web)
democap_test(robot_chain_test SOURCES robot_chain_test.cc DEPS democap_workcells LABELS web robot)
