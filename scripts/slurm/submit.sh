#!/usr/bin/env bash
# Submits a render in N parts and its merge (docs/distributed.md):
#
#   scripts/slurm/submit.sh SCENE.toml OUTDIR N IMAGE [render options…]
#
# The array job of scripts/slurm/render-array.sh, then scripts/slurm/merge.sh with
# --dependency=afterok on it (cancelled if a part fails: rerun that index, then submit
# scripts/slurm/merge.sh); prints the two job ids. Extra sbatch options go in
# SBATCH_OPTIONS (e.g. "--partition=long --time=2:00:00").
set -euo pipefail
if [ $# -lt 4 ]; then
  echo "usage: $0 SCENE.toml OUTDIR N IMAGE [render options…]" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
scene=$1 outdir=$2 parts=$3 image=$4
shift 4
mkdir -p "$outdir"
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTIONS:-} --array=0-$((parts - 1)) \
  --output="$outdir/part-%a.log" "$here/render-array.sh" "$scene" "$outdir" "$parts" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTIONS:-} --dependency=afterok:"$array" --kill-on-invalid-dep=yes \
  --output="$outdir/merge.log" "$here/merge.sh" "$outdir" "$parts" "$image")
echo "array job $array, merge job ${merge%%;*}"
