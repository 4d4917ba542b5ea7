#!/bin/bash
# One shard of a sweep per array task (docs/sweep.md, "On a Slurm cluster"):
#
#   jid=$(sbatch --parsable --array=0-15 experiments/slurm/sweep.sbatch SWEEP.yaml OUT)
#   sbatch --dependency=afterok:$jid experiments/slurm/merge.sbatch OUT
#
# Task K of an array of N writes OUT/shard_K (trials [K T / N, (K + 1) T / N)); the merge job
# writes OUT/merged, byte-identical in results.csv to the same sweep run on one machine.
# PROPRIO names the proprio binary (default: proprio on PATH).
#SBATCH --job-name=proprio-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output=proprio-sweep-%A_%a.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=0-(N-1) sweep.sbatch SWEEP.yaml OUT_DIR" >&2
  exit 2
fi
: "${SLURM_ARRAY_TASK_ID:?submit as an array job: sbatch --array=0-(N-1) ...}"
count=${SLURM_ARRAY_TASK_COUNT}
shard=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
mkdir -p "$2"
exec "${PROPRIO:-proprio}" sweep "$1" --out "$2/shard_${shard}" --shard "${shard}/${count}" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --no-progress
