#!/usr/bin/env bash
# Configures and builds democap into build/ (Release with debug info):
# every target, or only the targets named, e.g.
# `bash deploy/build.sh democap-server democap` (what deploy/demo.sh runs).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${DEMOCAP_JOBS:-$(nproc)}
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build -j "$jobs" "${targets[@]}"
