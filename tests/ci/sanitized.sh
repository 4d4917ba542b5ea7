#!/usr/bin/env bash
# CI: the whole tree built with AddressSanitizer + UndefinedBehaviorSanitizer (gcc; Debian's
# libraries stay uninstrumented) in its own build folder, and the whole ctest suite run there.
# Any sanitizer report fails its test (-fno-sanitize-recover=all, halt_on_error). The only
# suppressions are in tests/sanitizers/ (each one justified there). New tests are picked up as in
# the main build: it is the same tree.
#
# Env: PROPRIO_ASAN_BUILD_DIR (build-asan), PROPRIO_ASAN_CTEST_ARGS (extra ctest arguments).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PROPRIO_ASAN_BUILD_DIR:-build-asan}
SUPP=$PWD/tests/sanitizers

start=$(date +%s)
cmake -S . -B "$BUILD" -DPROPRIO_SANITIZE=address,undefined -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPROPRIO_BUILD_BENCHMARKS=OFF > /dev/null
cmake --build "$BUILD" -j"$(nproc)"
built=$(date +%s)
echo "sanitized: build $(( built - start )) s"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp
export LSAN_OPTIONS=suppressions=$SUPP/lsan.supp:print_suppressions=0
# shellcheck disable=SC2086
ctest --test-dir "$BUILD" --output-on-failure -j2 --timeout 1800 ${PROPRIO_ASAN_CTEST_ARGS:-}
echo "sanitized: tests $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
