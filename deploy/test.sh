#!/usr/bin/env bash
# Installs the packages, builds, and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
ctest --test-dir build --output-on-failure --timeout 300 -j 2
