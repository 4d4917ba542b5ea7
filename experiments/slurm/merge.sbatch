#!/bin/bash
# Merges the shards of a sweep array job (see sweep.sbatch):
#
#   sbatch --dependency=afterok:$jid experiments/slurm/merge.sbatch OUT
#
# writes OUT/merged (results.csv, timing.csv, summary.md, summary.json, figures).
#SBATCH --job-name=proprio-sweep-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output=proprio-sweep-merge-%j.out
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: sbatch --dependency=afterok:JOBID merge.sbatch OUT_DIR" >&2
  exit 2
fi
shopt -s nullglob
shards=("$1"/shard_*)
if [ ${#shards[@]} -eq 0 ]; then
  echo "merge.sbatch: no shard folders in $1" >&2
  exit 1
fi
exec "${PROPRIO:-proprio}" sweep-merge "${shards[@]}" --out "$1/merged"
