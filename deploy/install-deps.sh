#!/usr/bin/env bash
# Installs every Debian 12 package democap needs to build, test and run.
# Run as root (or with sudo) on a fresh machine. `--no-browsers` (deploy/demo.sh)
# leaves out what only the web viewer's browser tests run: chromium,
# firefox-esr, Xvfb and Mesa.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
browsers=1
for arg in "$@"; do
  case "$arg" in
    --no-browsers) browsers=0 ;;
    *) echo "install-deps.sh: unknown option '$arg' (only --no-browsers)" >&2; exit 2 ;;
  esac
done
# ccache: the build's compiler launcher when present (top CMakeLists.txt).
# libhdf5-dev: the HDF5 export (server/export/); python3-*: the Python client
# (clients/python/, its stubs from protobuf-compiler-grpc's grpc_python_plugin)
# and its tests (tests/python/: pytest, h5py); python3-matplotlib: the plots of
# docs/tools/ (plot_palm_speed.py, plot_plan.py). libssl-dev and openssl: the
# tokens' PBKDF2 (server/rpc/auth/) and the lab CA (deploy/make-lab-ca.sh).
# clang-14, libclang-rt-14-dev: the libFuzzer targets (tests/fuzz/, libFuzzer and
# the sanitizer runtimes).
# libpq-dev: the PostgreSQL backend of storage/ (issue 18; libpq itself, not
# Debian 12's libpqxx 6.4: docs/storage.md); postgresql: the server the tests
# start (tests/pg/) and an archive's.
packages=(
  build-essential cmake ninja-build pkg-config git ccache
  protobuf-compiler protobuf-compiler-grpc libprotobuf-dev libgrpc++-dev
  libsqlite3-dev sqlite3 libspdlog-dev libeigen3-dev libbullet-dev libassimp-dev
  nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev libboost-dev
  liburdfdom-dev liborocos-kdl-dev
  libfcl-dev libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libhdf5-dev libssl-dev openssl
  python3-grpcio python3-protobuf python3-numpy python3-h5py python3-pytest
  python3-matplotlib
  clang-14 libclang-rt-14-dev
  libpq-dev postgresql
)
if ((browsers)); then
  packages+=(chromium firefox-esr xvfb libgl1-mesa-dri)
fi
# Node.js and npm: the web viewer's npm packages (npm ci at build time) and
# its browser tests (playwright-core needs Node.js >= 20). Debian's nodejs
# and npm packages unless a node with npm is already installed (this
# machine image's NodeSource nodejs 20 bundles npm and conflicts with
# Debian's npm package).
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  packages+=(nodejs npm)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "all ${#packages[@]} packages already installed"
fi
node_major=$(node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0)
if ((node_major < 20)); then
  echo "warning: Node.js $(node --version 2>/dev/null) is older than 20: the web viewer's browser tests (playwright-core) need 20" >&2
fi
