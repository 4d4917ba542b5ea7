#!/usr/bin/env bash
# CI: ThreadSanitizer on the concurrency tests only, in their own build folder (build-tsan/, gcc,
# -fsanitize=thread, -O1 -g1 from cmake/proprio_sanitize.cmake, NDEBUG never defined):
#   - ObserverThreads.*: four observers on plain std::threads over one shared, const stream;
#   - the sweep's worker pool with two jobs (the same runSweepFile that `proprio sweep --jobs 2`
#     calls): Sweep.JobsAndShardsGiveTheSameBytes (single-contact observers) and
#     Sweep.MultiContactEstimatorPlugsIn (the multi-contact estimator with Ceres).
# halt_on_error=1: the first race report fails the step. Only the two test executables and the
# libraries they link are built (not the rest of the suite, not the benchmarks). No suppressions.
#
# Env: PROPRIO_TSAN_BUILD_DIR (build-tsan).
# Measured (/usr/bin/time -v, shared 2-core machine at load about 2, 2026-12-18): build from
# scratch 355 s, tests 56 s (ObserverThreads 10 s, the two sweeps 30 s and 15 s), no report.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PROPRIO_TSAN_BUILD_DIR:-build-tsan}

start=$(date +%s)
# Ninja for a new folder (as scripts/setup.sh); one configured before keeps its generator.
GENERATOR=()
[ -f "$BUILD/CMakeCache.txt" ] || GENERATOR=(-G Ninja)
cmake -S . -B "$BUILD" "${GENERATOR[@]}" -DPROPRIO_SANITIZE=thread -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPROPRIO_BUILD_BENCHMARKS=OFF > /dev/null
cmake --build "$BUILD" -j"$(nproc)" --target proprio_test_core_observer_threads \
  proprio_test_experiments_sweep
built=$(date +%s)
echo "tsan: build $(( built - start )) s"

export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:history_size=4
"$BUILD/tests/proprio_test_core_observer_threads" --gtest_filter='ObserverThreads.*'
"$BUILD/tests/proprio_test_experiments_sweep" \
  --gtest_filter='Sweep.JobsAndShardsGiveTheSameBytes:Sweep.MultiContactEstimatorPlugsIn'
echo "tsan: tests $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
