#!/usr/bin/env bash
# Light-sampling efficiency: renders each scene of benches/lights/ with a specula binary under
# the three strategies of `--lights` — bsdf (paths find the lights only by hitting them), nee
# (light sampling only), mis (both, power heuristic) — at equal spp, and prints a table per
# scene and strategy: render time, mean variance, efficiency and its ratio to bsdf, with the
# mean luminance beside them (the three strategies estimate the same image: their means must
# agree within the noise).
#
# The figures are those of `specula render --stats` (src/stats.rs, RenderStats):
# `render_seconds`; `mean_variance`, the mean over pixels of the variance of the pixel's
# luminance estimate (Welford's s²/n of its samples' Rec. 709 luminance); `efficiency`,
# 1 / (mean_variance × render_seconds); `mean_luminance`. With -n REPS each strategy renders
# REPS times (seeds 0..REPS−1), the repetitions interleaved — repetition, scene, strategy — so
# that load from other work on the machine falls on every strategy alike, and the table gives
# the median of each field.
#
# With --mitsuba it also renders each scene's Mitsuba 3 twin (benches/mitsuba/lights.py: the
# `path` integrator, which is MIS, in llvm_ad_rgb and llvm_ad_spectral) at the same spp and
# threads and prints those rows beside specula's; their variance is the same quantity, from
# Mitsuba's `moment` integrator (see lights.py), and their time that of `mi.render` after a
# warm-up call. --no-specula runs the Mitsuba half alone.
#
# Usage: benches/lights.sh SPECULA_BINARY [-n REPS] [--spp N] [--rgb] [--threads N]
#                          [--scene NAME]... [--mitsuba] [--no-specula]
#                          [--mitsuba-variants "llvm_ad_rgb llvm_ad_spectral"] [--out DIR]
#                          [-- extra specula render flags]
#   SPECULA_BINARY  the `specula` program to measure (with `--lights`); ignored with --no-specula
#   -n REPS         repetitions (default 1)
#   --spp N         samples per pixel for every run (default: each scene's own, 64)
#   --rgb           specula's RGB mode (default spectral)
#   --threads N     render threads of specula and Mitsuba (default 2)
#   --scene NAME    a scene of benches/lights/ (NAME.toml; repeatable; default all)
#   --out DIR       images, --stats JSON and the Mitsuba JSON (default target-dir/lights)
# Needs: the assets (scripts/setup.sh), python3; for --mitsuba the venv of
# benches/mitsuba/render.py --install (and libllvm19 on Debian 12).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage >&2; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; esac
bin=$1; shift

reps=1 spp="" mode=spectral threads=2 mitsuba=0 specula=1 out="" scenes=()
mvariants="llvm_ad_rgb llvm_ad_spectral"
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    -n) reps=$2; shift ;;
    --spp) spp=$2; shift ;;
    --rgb) mode=rgb ;;
    --threads) threads=$2; shift ;;
    --scene) scenes+=("$2"); shift ;;
    --mitsuba) mitsuba=1 ;;
    --no-specula) specula=0; mitsuba=1 ;;
    --mitsuba-variants) mvariants=$2; shift ;;
    --out) out=$2; shift ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) usage; exit 0 ;;
    *) echo "lights.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

out=${out:-${CARGO_TARGET_DIR:-$root/target}/lights}
mkdir -p "$out"
if [ ${#scenes[@]} -eq 0 ]; then
  for f in "$root"/benches/lights/*.toml; do scenes+=("$(basename "$f" .toml)"); done
fi
for s in "${scenes[@]}"; do
  [ -f "$root/benches/lights/$s.toml" ] || { echo "lights.sh: no scene benches/lights/$s.toml" >&2; exit 2; }
done
for a in models/assets/bunny00.off models/assets/env/city.exr; do
  [ -s "$root/$a" ] || { echo "lights.sh: $a missing: run scripts/setup.sh --no-apt" >&2; exit 1; }
done
strategies=(bsdf nee mis)
spp_flag=()
[ -n "$spp" ] && spp_flag=(--spp "$spp")

failed=0
if [ "$specula" -eq 1 ]; then
  [ -x "$bin" ] || { echo "lights.sh: $bin is not an executable" >&2; exit 2; }
  if ! "$bin" render --help 2>/dev/null | grep -q -- '--lights'; then
    echo "lights.sh: warning: $bin has no --lights flag; its renders will fail" >&2
  fi
  for ((r = 0; r < reps; r++)); do
    for s in "${scenes[@]}"; do
      for strat in "${strategies[@]}"; do
        tag="$s-$mode-$strat-$r"
        rm -f "$out/$tag.json"
        if ! "$bin" render "$root/benches/lights/$s.toml" -q --lights "$strat" "--$mode" \
          --threads "$threads" --seed "$r" "${spp_flag[@]}" "${extra[@]}" \
          -o "$out/$tag.exr" --stats "$out/$tag.json" 2> "$out/$tag.err"; then
          echo "lights.sh: $s --lights $strat failed: $(head -n 1 "$out/$tag.err")" >&2
          rm -f "$out/$tag.json"
          failed=1
        fi
      done
    done
  done
fi

if [ "$mitsuba" -eq 1 ]; then
  margs=()
  for s in "${scenes[@]}"; do margs+=(--scene "$root/benches/lights/$s.toml"); done
  for v in $mvariants; do margs+=(--variant "$v"); done
  # Mitsuba's table goes to stderr (its rows are printed again below, beside specula's).
  if ! python3 "$root/benches/mitsuba/lights.py" "${margs[@]}" "${spp_flag[@]}" --threads "$threads" \
    --repeats "$reps" --json "$out/mitsuba.json" >&2; then
    echo "lights.sh: benches/mitsuba/lights.py failed" >&2
    failed=1
  fi
fi

python3 - "$out" "$mode" "$reps" "$specula" "$mitsuba" "${scenes[@]}" <<'EOF'
import json, os, statistics, sys

out, mode, reps, specula, mitsuba = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1", sys.argv[5] == "1"
scenes = sys.argv[6:]
strategies = ["bsdf", "nee", "mis"]

def median(xs):
    return statistics.median(xs) if xs else None

rows = {}  # (scene, renderer, strategy) -> (spp, time, variance, efficiency, luminance)
if specula:
    for s in scenes:
        for strat in strategies:
            runs = []
            for r in range(reps):
                p = os.path.join(out, f"{s}-{mode}-{strat}-{r}.json")
                if os.path.exists(p):
                    with open(p) as f:
                        runs.append(json.load(f))
            if runs:
                rows[(s, f"specula {mode}", strat)] = (
                    runs[0]["spp"],
                    median([d["render_seconds"] for d in runs]),
                    median([d["mean_variance"] for d in runs]),
                    median([d["efficiency"] for d in runs]),
                    median([d["mean_luminance"] for d in runs]),
                )
            else:
                rows[(s, f"specula {mode}", strat)] = None
mrows = []
if mitsuba and os.path.exists(os.path.join(out, "mitsuba.json")):
    with open(os.path.join(out, "mitsuba.json")) as f:
        for r in json.load(f):
            key = (r["scene"], f"mitsuba {r['variant']}", "mis (path)")
            rows[key] = (r["spp"], r["median_s"], r.get("mean_variance"), r.get("efficiency"), r.get("mean_luminance"))
            mrows.append(key)

def fmt(x, spec):
    return "-" if x is None else format(x, spec)

print(f"| scene | renderer | strategy | spp | time s | mean variance | efficiency | vs bsdf | mean luminance |")
print("|---|---|---|---|---|---|---|---|---|")
for s in scenes:
    keys = [k for k in rows if k[0] == s and k[1].startswith("specula")]
    keys += [k for k in mrows if k[0] == s]
    base = rows.get((s, f"specula {mode}", "bsdf"))
    for k in keys:
        v = rows[k]
        if v is None:
            print(f"| {s} | {k[1]} | {k[2]} | - | failed | - | - | - | - |")
            continue
        spp, t, var, eff, lum = v
        ratio = eff / base[3] if base and eff is not None and base[3] else None
        print(f"| {s} | {k[1]} | {k[2]} | {spp} | {fmt(t, '.3f')} | {fmt(var, '.4e')} | {fmt(eff, '.4e')} | "
              f"{fmt(ratio, '.2f')} | {fmt(lum, '.4f')} |")
EOF
exit "$failed"
