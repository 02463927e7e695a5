#!/usr/bin/env bash
# Fuzzes each libFuzzer target for a fixed time over its seed corpus:
#   bash tests/fuzz/run.sh BUILD_DIR SECONDS [TARGET...]
# (default: every target). New inputs go to BUILD_DIR/fuzz-corpus/<name>
# (the committed seeds are only read); a crash, leak, sanitizer report or
# timeout leaves its input in BUILD_DIR/fuzz-artifacts/ and fails the run.
# Prints each target's last libFuzzer status line (execs, cov, ft).
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:?usage: run.sh BUILD_DIR SECONDS [TARGET...]}
seconds=${2:?usage: run.sh BUILD_DIR SECONDS [TARGET...]}
shift 2
targets=("$@")
if ((${#targets[@]} == 0)); then
  targets=(leap_json_fuzz hand_frame_fuzz assembly_spec_fuzz workcell_spec_fuzz web_request_fuzz
           flags_fuzz)
fi
mkdir -p "$build/fuzz-artifacts" "$build/fuzz-logs"
failed=0
for t in "${targets[@]}"; do
  name=${t%_fuzz}
  mkdir -p "$build/fuzz-corpus/$name"
  log="$build/fuzz-logs/$t.log"
  # -timeout: one input taking 30 s is a finding (a spec that hangs the server's
  # load). Not less: a two-robot workcell loads 14 meshes under ASan, 1.8 s
  # alone and 12 s on the loaded machine (docs/security.md).
  if "$build/tests/fuzz/$t" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/$t-" \
      "$build/fuzz-corpus/$name" "tests/fuzz/corpus/$name" >"$log" 2>&1; then
    echo "$t: ok: $(grep -E '^#[0-9]+' "$log" | tail -1)"
  else
    echo "$t: FAILED (log $log):"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$log" | head -10 || true
    failed=1
  fi
done
exit "$failed"
