#!/usr/bin/env bash
# CI: the whole tree built with AddressSanitizer + UndefinedBehaviorSanitizer (gcc; Debian's
# libraries stay uninstrumented) in its own build folder (build-asan/, -O1 -g1
# -fno-omit-frame-pointer, NDEBUG never defined, no benchmarks), and the whole ctest suite run there.
# Any sanitizer report fails its test (-fno-sanitize-recover=all, halt_on_error). The only
# suppressions are in tests/sanitizers/ (each one justified there; none needed so far). New tests
# are picked up as in the main build: it is the same tree.
#
# Kept inside CI's time limit by:
#   - the soak: PROPRIO_ASAN_SOAK_SECONDS (default 600 s simulated, 10 min instead of the hour)
#     reaches the soak through PROPRIO_SOAK_SECONDS and ctest labels it `soak_short`; the normal
#     build keeps the full hour. Its checks are the same (no NaN, first vs last window, which
#     shrink to 100 s), but for the RSS bound, which LeakSanitizer replaces under ASan.
# Measured on the shared 2-core machine (load 5-10, so wall times are inflated; CPU is the figure):
#   build from scratch (no ccache hits): 1389 s user + 174 s sys = 26 CPU-min (71 min wall at
#   load 6-10); on an idle 2-core CI machine about 14 min.
#   suite (run here in four parts, summed): 1666 s user + 478 s sys = 36 CPU-min, an upper bound
#   (one part re-ran 23 tests); on an idle 2-core CI machine about 18-20 min. The 600 s soak alone
#   is 288 s (2.2x real time). Whole step: about 35 min.
#   Session 5, in .ci/run at load 2-3 (build partly from ccache): build 543 s, suite 938 s wall,
#   284/284 passed (the short soak 266 s).
#   Found and fixed: tests/support/count_allocations.h replaced delete but not the nothrow new
#   (alloc-dealloc-mismatch on FCL's new (nothrow) T[]). Under ASan the soak's RSS bound is
#   replaced by LeakSanitizer (ASan's quarantine grows the RSS by design: 23 MB in 600 s).
#
# Env: PROPRIO_ASAN_BUILD_DIR (build-asan), PROPRIO_ASAN_SOAK_SECONDS (600), PROPRIO_ASAN_CTEST_ARGS
# (extra ctest arguments).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PROPRIO_ASAN_BUILD_DIR:-build-asan}
SUPP=$PWD/tests/sanitizers
SOAK_SECONDS=${PROPRIO_ASAN_SOAK_SECONDS:-600}

start=$(date +%s)
cmake -S . -B "$BUILD" -DPROPRIO_SANITIZE=address,undefined -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPROPRIO_BUILD_BENCHMARKS=OFF -DPROPRIO_SOAK_SECONDS="$SOAK_SECONDS" > /dev/null
cmake --build "$BUILD" -j"$(nproc)"
built=$(date +%s)
echo "sanitized: build $(( built - start )) s"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp
export LSAN_OPTIONS=suppressions=$SUPP/lsan.supp:print_suppressions=0
# shellcheck disable=SC2086
ctest --test-dir "$BUILD" --output-on-failure -j2 --timeout 1800 ${PROPRIO_ASAN_CTEST_ARGS:-}
echo "sanitized: tests $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
