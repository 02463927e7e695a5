# The Python client and the HDF5 export against a real server (pytest from
# Debian's python3-pytest, /usr/bin/python3). Exit 5 (pytest collected
# nothing, e.g. a -k that matches no test) is reported as skipped, not passed.
add_test(NAME python_client_test
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_client_test PROPERTIES
  ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/clients/python;DEMOCAP_SERVER_BIN=$<TARGET_FILE:democap-server>;DEMOCAP_CLI_BIN=$<TARGET_FILE:democap>;DEMOCAP_SOURCE_DIR=${PROJECT_SOURCE_DIR};DEMOCAP_PG_BIN=$<TARGET_FILE:democap-test-pg>"
  SKIP_RETURN_CODE 5 TIMEOUT 300 RUN_SERIAL TRUE LABELS "realtime;python")
