#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine for proprio: installs the missing Debian packages (as root, or
# through sudo), then configures and builds into ./build. Idempotent; safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config git clang-format
  libsimbody-dev libeigen3-dev libfcl-dev coinor-libipopt-dev libassimp-dev
  liburdfdom-dev libqhull-dev libtinyxml-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libspdlog-dev libgtest-dev libgmock-dev libbenchmark-dev libceres-dev
  slurm-wlm munge
  libjs-three chromium
  clang libclang-rt-14-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "proprio setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

BUILD_DIR=${PROPRIO_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build "$BUILD_DIR" -j"$(nproc)"
