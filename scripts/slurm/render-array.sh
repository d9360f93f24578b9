#!/usr/bin/env bash
# One part of a render per task of a Slurm job array (docs/distributed.md):
#
#   sbatch --array=0-$((N-1)) scripts/slurm/render-array.sh SCENE.toml OUTDIR N [render options…]
#
# Task K renders part K of N (`--part auto/N`: K is SLURM_ARRAY_TASK_ID) into
# OUTDIR/part-K-of-N.exr, a render state, with as many threads as the task has CPUs. N is given
# rather than read from SLURM_ARRAY_TASK_COUNT so that a failed index rerun alone
# (`sbatch --array=K …`) is still part K of N. OUTDIR must be on storage every node sees.
# SPECULA names the program (default: specula on the PATH).
#SBATCH --job-name=specula-part
#SBATCH --cpus-per-task=1
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch --array=0-\$((N-1)) $0 SCENE.toml OUTDIR N [render options…]" >&2
  exit 2
fi
scene=$1 outdir=$2 parts=$3
shift 3
exec "${SPECULA:-specula}" render "$scene" --part "auto/$parts" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" -q -o "$outdir/part-{K}-of-{N}.exr" "$@"
