#!/usr/bin/env bash
# Reproduces the render-speed table of docs/performance.md in one command:
# specula (spectral and RGB, 1 and 2 threads) against Mitsuba 3 (scalar_spectral,
# llvm_ad_spectral, llvm_ad_rgb) on the golden bunny (depth 8) and the glass elephant (depth 16)
# in city.exr, 512×512, 16 spp. The runs are interleaved — for each repetition and scene:
# specula, then Mitsuba, mode by mode — so that load from other processes hits both alike;
# the table gives medians over the repetitions. Before each specula render a compute-only
# loop (benches/c/ceiling.c) runs on as many threads: its scaling in the same minutes is the
# machine's own ceiling for specula's 1 → 2 thread scaling (on a VM whose cores are shared with
# other work on the host it falls short of 2). After the 1- and 2-thread renders of a scene and
# mode, two 1-thread renders run at once as two processes, which share nothing but the machine:
# how much longer their tiles take than a lone 1-thread render's is what the machine costs a
# second busy core, against which the 2-thread render's own cost is set (the table's scaling
# decomposition, from each render's --stats).
#
# Usage: scripts/render-bench.sh [-n REPS] [--size N] [--spp N] [--install] [--no-build]
#                                [--no-ratio] [--mitsuba-threads "2"|"1 2"] [--out DIR]
#   -n REPS             repetitions (default 5)
#   --install           create the Mitsuba venv (benches/mitsuba/render.py --install) if absent
#   --no-build          use the existing release binary
#   --no-ratio          skip the traversal-only replay (cargo bench --bench render, ratio mode)
#   --mitsuba-threads   thread counts for Mitsuba (default "2")
#   --out DIR           raw results (default target-dir/render-bench)
# Needs: the assets (scripts/setup.sh), python3, a C compiler (cc); Mitsuba's llvm variants
# need libLLVM ≥ 16 (Debian 12: apt-get install libllvm19; render.py --install does it when
# root).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

reps=5 size=512 spp=16 install=0 build=1 ratio=1 mthreads="2" out=""
while [ $# -gt 0 ]; do
  case "$1" in
    -n) reps=$2; shift ;;
    --size) size=$2; shift ;;
    --spp) spp=$2; shift ;;
    --install) install=1 ;;
    --no-build) build=0 ;;
    --no-ratio) ratio=0 ;;
    --mitsuba-threads) mthreads=$2; shift ;;
    --out) out=$2; shift ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "render-bench.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

target=${CARGO_TARGET_DIR:-$root/target}
bin="$target/release/specula"
out=${out:-$target/render-bench}
mkdir -p "$out"
results="$out/results.jsonl"
: > "$results"

for a in models/assets/bunny00.off models/assets/elephant.off models/assets/env/city.exr; do
  [ -s "$a" ] || { echo "render-bench.sh: $a missing: run scripts/setup.sh --no-apt" >&2; exit 1; }
done
if [ "$build" -eq 1 ]; then cargo build --release -q; fi
# A target directory shared by several work trees holds one release/specula, the last one
# linked by any of them: take the binary whose debug info names this tree (its DWARF comp_dir)
# from release/deps (the command-line program, not a test binary: it answers --version), and
# copy it, so that a concurrent build cannot swap it mid-run.
pick_bin() {
  local f
  for f in $(ls -t "$target"/release/deps/specula-* 2>/dev/null); do
    case "$f" in *.d) continue ;; esac
    [ -x "$f" ] || continue
    "$f" --version 2>/dev/null | grep -q '^specula ' || continue
    if [ "$(strings "$f" | grep -cx "$root")" -gt 0 ]; then echo "$f"; return; fi
  done
  echo "$bin"
}
src_bin=$(pick_bin)
[ -x "$src_bin" ] || { echo "render-bench.sh: no $src_bin" >&2; exit 1; }
cp "$src_bin" "$out/specula"
bin="$out/specula"
echo "render-bench: specula binary $src_bin (copied to $bin)" >&2

ceiling="$out/ceiling"
cc -O2 -pthread -o "$ceiling" benches/c/ceiling.c

mitsuba=benches/mitsuba/render.py
venv=${MITSUBA_VENV:-/tmp/mi}
if [ ! -x "$venv/bin/python" ]; then
  if [ "$install" -eq 1 ]; then python3 "$mitsuba" --install; else
    echo "render-bench.sh: no Mitsuba venv at $venv (use --install); running specula only" >&2
    mitsuba=""
  fi
fi

echo "render-bench: $reps repetitions, ${size}x${size}, $spp spp; load at start: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
load_start=$(cut -d' ' -f1 /proc/loadavg)
declare -A file=([bunny]=models/bunny-gold.toml [elephant]=models/elephant-glass-city.toml)
declare -A depth=([bunny]=8 [elephant]=16)
declare -A variants=([spectral]="scalar_spectral llvm_ad_spectral" [rgb]="llvm_ad_rgb")

# specula_render SCENE MODE THREADS STATS [EXTRA...]: one specula render (on Embree) with its
# --stats; record SCENE MODE THREADS REP WHO STATS...: its line(s) of the results.
specula_render() {
  local scene=$1 mode=$2 t=$3 stats=$4
  shift 4
  "$bin" render "${file[$scene]}" --size "${size}x${size}" --spp "$spp" \
    --max-depth "${depth[$scene]}" "--$mode" --threads "$t" "$@" --accel embree -q \
    --stats "$stats" -o "${stats%.json}.exr"
}
record() {
  python3 - "$@" >> "$results" <<'EOF'
import json, sys
scene, mode, t, rep, who = sys.argv[1:6]
for path in sys.argv[6:]:
    s = json.load(open(path))
    print(json.dumps({"who": who, "scene": scene, "mode": mode, "threads": int(t), "rep": int(rep),
                      "s": s["render_seconds"], "rays": s["total_rays"], "setup_s": s["setup_seconds"],
                      "tile_s": s["tile_thread_seconds"], "busy": s["busy_fraction"]}))
EOF
}

for rep in $(seq 1 "$reps"); do
  for scene in bunny elephant; do
    for mode in spectral rgb; do
      # Each scene with its own settings ("default": the bunny splits its first 2 bounces, the
      # elephant plays Russian roulette from the first bounce, one path per sample like
      # Mitsuba's path tracer), and the elephant also with --split 2 (both branches followed on
      # its first 2 dielectric bounces).
      splits="default"
      [ "$scene" = elephant ] && splits="default 2"
      for split in $splits; do
      extra=() who=specula
      [ "$split" = default ] || { extra=(--split "$split"); who=specula-split$split; }
      for t in 1 2; do
        python3 -c 'import json, sys; print(json.dumps({"who": "ceiling", "scene": sys.argv[1], "mode": sys.argv[2], "threads": int(sys.argv[3]), "rep": int(sys.argv[4]), "s": float(sys.argv[5])}))' \
          "$scene" "$mode" "$t" "$rep" "$("$ceiling" "$t")" >> "$results"
        specula_render "$scene" "$mode" "$t" "$out/stats.json" "${extra[@]}"
        record "$scene" "$mode" "$t" "$rep" "$who" "$out/stats.json"
      done
      done
      # Two 1-thread renders at once, in two processes.
      specula_render "$scene" "$mode" 1 "$out/stats-a.json" &
      pid=$!
      specula_render "$scene" "$mode" 1 "$out/stats-b.json"
      wait "$pid"
      record "$scene" "$mode" 1 "$rep" specula-2proc "$out/stats-a.json" "$out/stats-b.json"
      [ -n "$mitsuba" ] || continue
      for v in ${variants[$mode]}; do
        for t in $mthreads; do
          # One warm-up (first, JIT-compiling) call and one timed call per repetition.
          # A Mitsuba call that hangs (3.9's scalar_spectral did once on 1 thread) is given up
          # after 120 s; render.py then leaves it out of its results.
          if python3 "$mitsuba" --scene "$scene" --variant "$v" --threads "$t" --width "$size" \
              --height "$size" --spp "$spp" --repeats 1 --timeout 120 --json "$out/mitsuba.json" \
              --exr-dir "$out" > "$out/mitsuba.log" 2>&1; then
            python3 - "$out/mitsuba.json" "$mode" "$rep" >> "$results" <<'EOF'
import json, sys
for r in json.load(open(sys.argv[1])):
    print(json.dumps({"who": r["variant"], "scene": r["scene"], "mode": sys.argv[2], "threads": r["threads"],
                      "rep": int(sys.argv[3]), "s": r["median_s"], "first_s": r["first_s"]}))
EOF
          else
            echo "render-bench: Mitsuba $v on $scene failed (see $out/mitsuba.log)" >&2
          fi
        done
      done
    done
  done
  echo "render-bench: repetition $rep of $reps done; load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
done

ratio_json=""
if [ "$ratio" -eq 1 ]; then
  # Traversal-only replay of the very rays each render traced (benches/render.rs), render and
  # replay alternating; medians of 3.
  echo "render-bench: traversal-only replay (cargo bench --bench render, ratio mode)" >&2
  ratio_json="$out/ratio.json"
  SPECULA_RATIO_JSON="$ratio_json" SPECULA_BENCH_SIZE="$size" SPECULA_BENCH_SPP="$spp" \
    cargo bench -q --bench render >&2
fi

load_end=$(cut -d' ' -f1 /proc/loadavg)
python3 benches/mitsuba/table.py "$results" "$load_start" "$load_end" "$reps" "$size" "$spp" "$ratio_json"
echo "render-bench: raw results in $results" >&2
