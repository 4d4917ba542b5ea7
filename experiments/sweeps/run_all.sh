#!/bin/bash
# Regenerates the README's sweep tables: runs the shipped sweeps with every core and prints their
# summary.md tables.
#   bash experiments/sweeps/run_all.sh [OUT_DIR (default out/sweeps)] [PROPRIO (default ./build/experiments/proprio)]
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/sweeps}
proprio=${2:-./build/experiments/proprio}
for s in surface_static single_vs_multi; do
  "$proprio" sweep "experiments/sweeps/$s.yaml" --out "$out/$s" --jobs "$(nproc)" --no-progress
done
