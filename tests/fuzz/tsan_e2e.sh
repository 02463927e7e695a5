#!/usr/bin/env bash
# ThreadSanitizer run of the end-to-end tests (issue 15 item 6; docs/security.md
# "ThreadSanitizer (not in CI)" has the build command, the findings and why not
# in CI). Usage: bash tests/fuzz/tsan_e2e.sh [BUILD_DIR [TEST...]] with
# BUILD_DIR a -DDEMOCAP_SANITIZE=thread build (default build-tsan). Each test
# binary runs whole; every process it starts (democap-server, democap) is of the
# same folder, so instrumented too, and writes its reports to
# BUILD_DIR/tsan/TEST.PID (TSan's log_path); suppressions: tests/fuzz/tsan.supp.
# Prints per test: gtest's exit code, wall time, the number of reports.
set -uo pipefail
cd "$(dirname "$0")/../.."
dir=${1:-build-tsan}
shift || true
tests=("$@")
if [ ${#tests[@]} -eq 0 ]; then
  tests=(auth_tokens_test security_test bad_input_test input_limits_test capture_path_test
         crash_test cli_record_test scene_e2e_test hand_mapping_e2e_test resim_difference_test
         admission_test)
fi
out="$PWD/$dir/tsan"
supp=${DEMOCAP_TSAN_SUPP:-$PWD/tests/fuzz/tsan.supp}  # another file (e.g. /dev/null): see what it hides
mkdir -p "$out"
total=0
for t in "${tests[@]}"; do
  bin=$(find "$dir/tests" -name "$t" -type f -executable | head -1)
  if [ -z "$bin" ]; then
    echo "$t: not built in $dir"
    continue
  fi
  rm -f "$out/$t".*
  start=$(date +%s)
  (cd "$(dirname "$bin")" &&
   TSAN_OPTIONS="suppressions=$supp second_deadlock_stack=1 log_path=$out/$t" \
     timeout 1800 "./$t" --gtest_brief=1 >"$out/$t.log" 2>&1)
  rc=$?
  reports=$(cat "$out/$t".[0-9]* 2>/dev/null | grep -c 'WARNING: ThreadSanitizer')
  grep -l 'ThreadSanitizer: failed\|FATAL: ThreadSanitizer' "$out/$t".[0-9]* 2>/dev/null && rc="$rc (TSan failed)"
  total=$((total + reports))
  echo "$t: rc $rc, $(($(date +%s) - start)) s, $reports TSan reports ($(uptime | sed 's/.*load/load/'))"
done
echo "TSan reports in all: $total (files: $out/TEST.PID; gtest output: $out/TEST.log)"
