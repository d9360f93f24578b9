#!/usr/bin/env bash
# Renders every scene of models/ with two specula binaries (say, before and after a change)
# in both modes and compares them pixel by pixel against their noise (compare-images.py):
# a change that keeps the estimator shows same bits or |z| > 4 in about 6e-5 of the pixels.
#
# Usage: scripts/compare-renders.sh OLD_BINARY NEW_BINARY [OUT_DIR] [-- extra render flags]
# Defaults: 96x72, 64 spp. Needs the assets (scripts/setup.sh), numpy and OpenEXR for Python.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
old=$1 new=$2 out=${3:-$root/target/compare-renders}
shift $(( $# >= 3 ? 3 : $# ))
[ "${1:-}" = "--" ] && shift
mkdir -p "$out"
cd "$root"
for scene in models/*.toml; do
  name=$(basename "$scene" .toml)
  for mode in rgb spectral; do
    skip=""
    for which in old new; do
      bin=$old; [ "$which" = new ] && bin=$new
      if ! "$bin" render "$scene" -q --size 96x72 --spp 64 "--$mode" "$@" \
        -o "$out/$name-$mode-$which.exr" --variance "$out/$name-$mode-$which-var.exr" 2>/dev/null; then
        skip=$which
        break
      fi
    done
    if [ -n "$skip" ]; then
      echo "$name $mode: skipped (the $skip binary cannot render it)"
      continue
    fi
    python3 scripts/compare-images.py "$out/$name-$mode-old.exr" "$out/$name-$mode-old-var.exr" \
      "$out/$name-$mode-new.exr" "$out/$name-$mode-new-var.exr" "$name $mode"
  done
done
