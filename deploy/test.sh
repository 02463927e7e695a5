#!/usr/bin/env bash
# Installs the packages, builds, and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
ctest --test-dir build --output-on-failure --timeout 300 -j 2
# Sanitizers and fuzzing (issue 15; docs/security.md "Sanitizers", "Fuzzing"),
# after the tests above, in a clang build folder of their own (build-fuzz/);
# any finding fails.
bash tests/fuzz/ci.sh
