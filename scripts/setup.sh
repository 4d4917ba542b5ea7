#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine for proprio: installs the missing Debian packages (as root, or
# through sudo), then configures and builds into ./build. Idempotent; safe to re-run.
#
#   bash scripts/setup.sh            everything: every package, then every target (the library,
#                                    `proprio`, tests, benchmarks, notebooks)
#   bash scripts/setup.sh proprio    the main job's program only (README command 1): the packages
#                                    it builds and runs with, then the `proprio` target; the same
#                                    ./build, so a later run without arguments builds the rest
#
# Prints the wall time of each part (installs, configure, build).
set -euo pipefail
cd "$(dirname "$0")/.."

# What the libraries and `proprio` build and run with (libjs-three: `proprio run` inlines three.js
# into view.html).
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libsimbody-dev libeigen3-dev libfcl-dev coinor-libipopt-dev libassimp-dev
  liburdfdom-dev libqhull-dev libtinyxml-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libspdlog-dev libceres-dev libgtest-dev libgmock-dev libbenchmark-dev
  libjs-three
)
# What the tests and CI add: the formatting check, a local Slurm, the viewer's browser test, and
# clang for the sanitized and fuzz builds (GoogleTest above: the build is configured with its
# tests either way, so that a later run without arguments only builds).
TEST_PACKAGES=(
  clang-format
  slurm-wlm munge
  chromium
  clang libclang-rt-14-dev
)
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || PACKAGES+=("${TEST_PACKAGES[@]}")

t0=$SECONDS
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
t1=$SECONDS

BUILD_DIR=${PROPRIO_BUILD_DIR:-build}
# Ninja for a new build folder: it compiles a target's sources while the libraries it links are
# still being built, where make waits for each library in turn. A folder configured before keeps
# its generator.
GENERATOR=()
[ -f "$BUILD_DIR/CMakeCache.txt" ] || GENERATOR=(-G Ninja)
cmake -S . -B "$BUILD_DIR" "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
t2=$SECONDS
if [ ${#TARGETS[@]} -gt 0 ]; then
  cmake --build "$BUILD_DIR" -j"$(nproc)" --target "${TARGETS[@]}"
else
  cmake --build "$BUILD_DIR" -j"$(nproc)"
fi
echo "proprio setup: installs $(( t1 - t0 )) s, configure $(( t2 - t1 )) s, build $(( SECONDS - t2 )) s"
