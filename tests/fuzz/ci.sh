#!/usr/bin/env bash
# CI's sanitizer and fuzzing steps (deploy/test.sh runs it after the normal
# tests; docs/security.md says why this subset and what it costs). One clang
# build folder, build-fuzz/ (DEMOCAP_FUZZ=ON: every library under ASan +
# UBSan without recovery, with libFuzzer's coverage), serves both:
# 1. the unit tests below, each binary run whole; any sanitizer report fails;
# 2. the end-to-end tests below (a real server on loopback, the server binary
#    and the CLI they start are built here too, so under the same sanitizers),
#    each binary run whole: the ones whose assertions do not depend on ticks
#    keeping time (docs/security.md says which are left out and why);
# 3. the six libFuzzer targets, each once over its seeds and regression
#    inputs (ctest -L fuzz), then fuzzed for DEMOCAP_FUZZ_SECONDS (default
#    20) each by tests/fuzz/run.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
jobs=${DEMOCAP_JOBS:-$(nproc)}
fuzz_seconds=${DEMOCAP_FUZZ_SECONDS:-20}
unit_tests=(check_test input_text_test flags_test leap_json_test core_test storage_test
            bridge_api_test)
e2e_tests=(auth_tokens_test security_test bad_input_test input_limits_test capture_path_test
           crash_test cli_record_test scene_e2e_test hand_mapping_e2e_test resim_difference_test)
fuzzers=(leap_json_fuzz hand_frame_fuzz assembly_spec_fuzz workcell_spec_fuzz web_request_fuzz
         flags_fuzz)
targets=()
for t in "${unit_tests[@]}" "${e2e_tests[@]}" "${fuzzers[@]}" democap-server democap; do
  targets+=(--target "$t")
done
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DDEMOCAP_FUZZ=ON -DDEMOCAP_BUILD_BENCHMARKS=OFF
cmake --build build-fuzz -j "$jobs" "${targets[@]}"

export ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
for t in "${unit_tests[@]}" "${e2e_tests[@]}"; do
  bin=$(find build-fuzz/tests -name "$t" -type f -executable | head -1)
  echo "ASan+UBSan: $t"
  (cd "$(dirname "$bin")" && timeout 600 "./$t" --gtest_brief=1)
done
ctest --test-dir build-fuzz --output-on-failure -L fuzz -j 2
bash tests/fuzz/run.sh build-fuzz "$fuzz_seconds" "${fuzzers[@]}"
