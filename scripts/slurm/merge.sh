#!/usr/bin/env bash
# The merge of a render's parts, submitted to run once every task of the array succeeded
# (docs/distributed.md):
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID scripts/slurm/merge.sh OUTDIR N IMAGE [merge options…]
#
# Merges OUTDIR/part-K-of-N.exr, K = 0 … N−1, into IMAGE (.png or .exr). A missing or failed
# part makes the merge fail, naming the slices that are missing.
#SBATCH --job-name=specula-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch --dependency=afterok:JOBID $0 OUTDIR N IMAGE [merge options…]" >&2
  exit 2
fi
outdir=$1 parts=$2 image=$3
shift 3
files=()
for ((k = 0; k < parts; k++)); do files+=("$outdir/part-$k-of-$parts.exr"); done
exec "${SPECULA:-specula}" merge "${files[@]}" -o "$image" "$@"
