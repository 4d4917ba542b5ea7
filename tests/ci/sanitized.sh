#!/usr/bin/env bash
# CI: the whole tree built once with clang 14 under AddressSanitizer + UndefinedBehaviorSanitizer
# (Debian's libraries stay uninstrumented), with libFuzzer's coverage instrumentation on the
# readers the fuzzers drive (cmake/proprio_sanitize.cmake), in its own build folder (build-asan/,
# -O2 -g1 -fno-omit-frame-pointer, NDEBUG never defined, no benchmarks). -O2, not -O1: clang's -O1
# leaves Eigen's small fixed-size operations as calls, each with ASan's fake stack frame, and ran
# the simulations about 10x slower than the main build, for 7 % less compile time on plant.cpp.
# That one build serves:
#   - the whole ctest suite, every test executable, notebook and the install check (one ctest test
#     per GoogleTest suite, as in the main build), the soak shortened to
#     PROPRIO_ASAN_SOAK_SECONDS simulated (default 120; ctest label `soak_short`): the same code
#     paths as the hour, LeakSanitizer in place of the RSS bound;
#   - the three libFuzzer harnesses (linked with -fsanitize=fuzzer), which tests/ci/fuzz.sh runs
#     right after in this same folder.
# Any sanitizer report fails its test (-fno-sanitize-recover=all, halt_on_error). The only
# suppressions are in tests/sanitizers/ (each one justified there; none needed so far).
#
# Env: PROPRIO_ASAN_BUILD_DIR (build-asan), PROPRIO_ASAN_SOAK_SECONDS (180), PROPRIO_ASAN_CTEST_ARGS
# (extra ctest arguments). Timings: the step prints its build and test wall times; the latest
# closing note has the figures.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PROPRIO_ASAN_BUILD_DIR:-build-asan}
SUPP=$PWD/tests/sanitizers
SOAK_SECONDS=${PROPRIO_ASAN_SOAK_SECONDS:-180}

start=$(date +%s)
# shellcheck source=tests/ci/asan_configure.sh
source tests/ci/asan_configure.sh
asan_configure "$BUILD" -DPROPRIO_SOAK_SECONDS="$SOAK_SECONDS"
cmake --build "$BUILD" -j"$(nproc)"
built=$(date +%s)
echo "sanitized: build $(( built - start )) s"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp
export LSAN_OPTIONS=suppressions=$SUPP/lsan.supp:print_suppressions=0
# shellcheck disable=SC2086
ctest --test-dir "$BUILD" --output-on-failure -j2 --timeout 1800 ${PROPRIO_ASAN_CTEST_ARGS:-}
echo "sanitized: tests $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
