#!/usr/bin/env bash
# CI: runs the three libFuzzer harnesses of tests/fuzz for a bounded number of inputs each,
# starting from seed corpora made of the repository's own files (its URDFs, the scenario YAMLs,
# the fixture URDF, a short sensors.csv that `proprio run` writes here). Nothing generated is
# committed. Fails on the first crash; the crashing input is left in $BUILD/fuzz-artifacts/ and
# belongs in tests/fuzz/regressions/<harness>/ with its fix.
#
# The harnesses come from the sanitized build (tests/ci/sanitized.sh: clang 14, ASan+UBSan,
# -fsanitize=fuzzer-no-link on the libraries, the harnesses linked with -fsanitize=fuzzer), which
# CI runs just before: this script configures the same folder the same way, so after
# sanitized.sh the build below has nothing to do, and alone it builds only the harnesses.
#
# Env: PROPRIO_FUZZ_BUILD_DIR (build-asan, sanitized.sh's PROPRIO_ASAN_BUILD_DIR),
# PROPRIO_FUZZ_RUNS_<harness> (inputs per harness). The runs: urdf 20000, scenario 10000,
# sensor_log 8000 inputs, about 40 s on an idle 2-core machine (the three at once).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${PROPRIO_FUZZ_BUILD_DIR:-${PROPRIO_ASAN_BUILD_DIR:-build-asan}}
declare -A RUNS=(
  [urdf]=${PROPRIO_FUZZ_RUNS_urdf:-20000}
  [scenario]=${PROPRIO_FUZZ_RUNS_scenario:-10000}
  [sensor_log]=${PROPRIO_FUZZ_RUNS_sensor_log:-8000}
)
HARNESSES=(urdf scenario sensor_log)

start=$(date +%s)
# shellcheck source=tests/ci/asan_configure.sh
source tests/ci/asan_configure.sh
asan_configure "$BUILD"
cmake --build "$BUILD" -j"$(nproc)" --target "${HARNESSES[@]/#/proprio_fuzz_}" proprio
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
"$BUILD/experiments/proprio" run tests/fuzz/fixtures/short_stand.yaml \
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
