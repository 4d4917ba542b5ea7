#!/usr/bin/env bash
# CI: builds the libFuzzer harnesses of tests/fuzz (clang 14, -fsanitize=fuzzer,address,undefined)
# in their own build folder and runs each for a bounded number of inputs, starting from seed
# corpora made of the repository's own files (its URDFs, the scenario YAMLs, the fixture URDF, a
# short sensors.csv that the main build's `proprio run` writes here). Nothing generated is
# committed. Fails on the first crash; the crashing input is left in $BUILD/fuzz-artifacts/ and
# belongs in tests/fuzz/regressions/<harness>/ with its fix.
#
# Needs the main build (./build) for `proprio`. Env: PROPRIO_FUZZ_BUILD_DIR (build-fuzz),
# PROPRIO_FUZZ_RUNS_<harness> (inputs per harness). Measured on the shared 2-core machine (load
# ~15): urdf 238, scenario 142, sensor_log 105 inputs/s, so the defaults take about 4 min there
# and well under that on an idle CI machine. 2026-12-18 at load 7-8: the build from scratch (no
# ccache hits) 1230 s, the three runs together 44 s (20000 + 10000 + 8000 inputs, 0 crashes).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PROPRIO_FUZZ_BUILD_DIR:-build-fuzz}
MAIN_BUILD=${PROPRIO_BUILD_DIR:-build}
declare -A RUNS=(
  [urdf]=${PROPRIO_FUZZ_RUNS_urdf:-20000}
  [scenario]=${PROPRIO_FUZZ_RUNS_scenario:-10000}
  [sensor_log]=${PROPRIO_FUZZ_RUNS_sensor_log:-8000}
)
HARNESSES=(urdf scenario sensor_log)

start=$(date +%s)
cmake -S . -B "$BUILD" -DCMAKE_CXX_COMPILER=clang++ -DPROPRIO_FUZZ=ON \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPROPRIO_BUILD_BENCHMARKS=OFF > /dev/null
cmake --build "$BUILD" -j"$(nproc)" --target "${HARNESSES[@]/#/proprio_fuzz_}"
echo "fuzz: harnesses built in $(( $(date +%s) - start )) s"

# Seed corpora, fresh each run.
CORPUS=$BUILD/fuzz-corpus
rm -rf "$CORPUS" "$BUILD/fuzz-artifacts" "$BUILD/fuzz-seed-run"
for h in "${HARNESSES[@]}"; do
  mkdir -p "$CORPUS/$h" "$BUILD/fuzz-artifacts/$h"
  find "tests/fuzz/regressions/$h" -type f ! -name README.md -exec cp {} "$CORPUS/$h/" \;
done
cp models/proprio_humanoid/urdf/*.urdf tests/fuzz/fixtures/urdf/*.urdf "$CORPUS/urdf/"
cp experiments/*.yaml tests/fuzz/fixtures/*.yaml "$CORPUS/scenario/"
"$MAIN_BUILD/experiments/proprio" run tests/fuzz/fixtures/short_stand.yaml \
  --out "$BUILD/fuzz-seed-run" > /dev/null
head -n 12 "$BUILD/fuzz-seed-run/sensors.csv" > "$CORPUS/sensor_log/sensors_head.csv"
cp "$BUILD/fuzz-seed-run/sensors.csv" "$CORPUS/sensor_log/sensors.csv"

# The three harnesses run at once (each is one process; CI has 2 cores), then each is judged.
t0=$(date +%s)
declare -A PID
for h in "${HARNESSES[@]}"; do
  "$BUILD/tests/fuzz/proprio_fuzz_$h" -runs="${RUNS[$h]}" -seed=1 -timeout=20 \
    -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
    -artifact_prefix="$BUILD/fuzz-artifacts/$h/" "$CORPUS/$h" > "$BUILD/fuzz-$h.log" 2>&1 &
  PID[$h]=$!
done
failed=0
for h in "${HARNESSES[@]}"; do
  log=$BUILD/fuzz-$h.log
  if ! wait "${PID[$h]}"; then
    tail -n 60 "$log"
    echo "fuzz: $h FOUND A CRASH (input in $BUILD/fuzz-artifacts/$h/)"
    failed=1
    continue
  fi
  units=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1)
  echo "fuzz: $h: $units inputs executed, 0 crashes, $cov"
done
echo "fuzz: runs $(( $(date +%s) - t0 )) s"
[ "$failed" -eq 0 ] || exit 1
echo "fuzz: total $(( $(date +%s) - start )) s"
