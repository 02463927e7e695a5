#!/usr/bin/env bash
# Configures and builds democap into build/ (Release with debug info).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${DEMOCAP_JOBS:-$(nproc)}
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build -j "$jobs"
