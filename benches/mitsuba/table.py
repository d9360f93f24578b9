#!/usr/bin/env python3
"""The render-speed table of scripts/render-bench.sh from its raw results.

Usage: table.py RESULTS.jsonl LOAD_START LOAD_END REPS SIZE SPP [RATIO.json]
RESULTS.jsonl has one JSON object per run: who (specula, specula-split2, specula-2proc: one of two
1-thread renders run at once, a Mitsuba variant or ceiling: the compute-only loop of
benches/c/ceiling.c, run before each specula render), scene, mode, threads, rep, s (render
seconds), rays, setup_s, tile_s (the threads' summed seconds on tiles), busy (specula's --stats),
first_s (Mitsuba's first call). Medians are taken over whatever repetitions are present (a
partial file works).
"""
import json, os, statistics, sys
from collections import defaultdict
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
load0, load1, reps, size, spp = sys.argv[2:7]
ratio_path = sys.argv[7] if len(sys.argv) > 7 else ""
T = defaultdict(list); F = defaultdict(list); R = {}
for r in rows:
    k = (r["who"], r["scene"], r["mode"], r["threads"])
    T[k].append(r["s"])
    if "first_s" in r: F[k].append(r["first_s"])
    if "rays" in r: R[k] = r["rays"]
med = lambda v: statistics.median(v) if v else None
ratio = {}
if ratio_path and os.path.exists(ratio_path):
    for r in json.load(open(ratio_path)):
        ratio[(r["scene"], r["mode"], r["threads"])] = r
def ratio_columns(q):
    """The traversal-only Mrays/s and render/traversal cells of a ratio row: traced; all (the
    all-rays figures are absent from ratio files written before they were measured)."""
    if not q:
        return "–", "–"
    tr, rr = f"{q['traverse_mrays_s']:.2f}", f"{q['ratio']:.2f}"
    if "ratio_all" in q:
        tr += f"; {q['traverse_all_mrays_s']:.2f}"
        rr += f"; {q['ratio_all']:.2f}"
    return tr, rr
variants = {"spectral": ["llvm_ad_spectral", "scalar_spectral"], "rgb": ["llvm_ad_rgb"]}
print(f"\nspecula vs Mitsuba 3: {size}x{size}, {spp} spp, medians of {reps} interleaved repetitions; "
      f"1-min load average {load0} at start, {load1} at end (2 cores)\n")
# The last two columns (benches/render.rs's ratio mode): "traced" replays the rays the render
# traced through Embree alone (ratio = replay time / render time: the share of the render that
# is traversal); "all" replays every ray of the render, the camera rays the film mask answers
# without a traversal included (render Mrays/s ÷ Embree's Mrays/s on the same rays, as the
# "specula Mrays/s" column counts them).
print("| scene | mode | threads | specula s | specula Mrays/s | scaling 1→2 | Mitsuba variant | Mitsuba s (warm) | Mitsuba first call s | specula / Mitsuba | traversal-only Mrays/s: traced; all | render/traversal: traced; all |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
# "specula": each scene's own settings (the bunny splits its first 2 bounces; the elephant plays
# roulette from the first bounce, one path per sample, as Mitsuba's path tracer);
# "specula-split2": the elephant with --split 2 (both branches of its first 2 bounces).
for scene, who, label in [("bunny", "specula", "bunny"), ("elephant", "specula", "elephant"),
                          ("elephant", "specula-split2", "elephant, --split 2")]:
    for mode in ["spectral", "rgb"]:
        for t in [1, 2]:
            s = med(T[(who, scene, mode, t)])
            if s is None: continue
            rays = R[(who, scene, mode, t)]
            s1, s2 = med(T[(who, scene, mode, 1)]), med(T[(who, scene, mode, 2)])
            scal = f"{s1 / s2:.2f}×" if (t == 2 and s1 and s2) else ""
            q = ratio.get((scene, mode, t)) if who == "specula" else None
            tr, rr = ratio_columns(q)
            mv = [v for v in variants[mode] if T[(v, scene, mode, t)]] or [None]
            for v in mv:
                if v is None:
                    ms = first = cmp = "–"; vn = "–"
                else:
                    m = med(T[(v, scene, mode, t)]); vn = v
                    ms = f"{m:.3f}"; first = f"{med(F[(v, scene, mode, t)]):.3f}"; cmp = f"{s / m:.2f}"
                print(f"| {label} | {mode} | {t} | {s:.3f} | {rays / s / 1e6:.2f} | {scal} | {vn} | {ms} | {first} | {cmp} | {tr} | {rr} |")

# Mitsuba's own scaling, where it ran on 1 and 2 threads (--mitsuba-threads "1 2").
mscal = []
for scene in ["bunny", "elephant"]:
    for mode in ["spectral", "rgb"]:
        for v in variants[mode]:
            m1, m2 = med(T[(v, scene, mode, 1)]), med(T[(v, scene, mode, 2)])
            if m1 and m2:
                mscal.append(f"{v} on the {scene} {m1 / m2:.2f}×")
if mscal:
    print("\nMitsuba's 1 → 2 thread scaling in the same runs (medians): " + ", ".join(mscal))
# The compute-only loop does the same work per thread at 1 and 2 threads: 2 × t1 / t2.
c1 = [r["s"] for r in rows if r["who"] == "ceiling" and r["threads"] == 1]
c2 = [r["s"] for r in rows if r["who"] == "ceiling" and r["threads"] == 2]
if c1 and c2:
    per = sorted(2 * a / b for a, b in zip(c1, c2))
    print(f"\nThe machine's ceiling in the same runs (benches/c/ceiling.c, the same arithmetic on each "
          f"thread, no memory traffic, before each specula render): 1 → 2 thread scaling "
          f"{2 * med(c1) / med(c2):.2f}× (medians; per run {per[0]:.2f}–{per[-1]:.2f}×, {len(per)} runs)")

# specula's 1 → 2 thread scaling taken apart (each render's --stats): scaling = 2 × (busy at 2T ÷
# busy at 1T) ÷ (tile time at 2T ÷ at 1T), where busy is the share of the render's thread time on
# tiles (the rest: the set-up, and waiting for a pass's last tile) and the tile time is summed
# over the threads, so its ratio is how much more the same tiles cost with both cores busy. Two
# 1-thread processes at once share nothing but the machine: their tiles' cost over a lone
# render's is what a second busy core costs on this machine, and 2 × t1 ÷ t their scaling.
P = defaultdict(list)
for r in rows:
    if r["who"] == "specula-2proc" and "tile_s" in r:
        P[(r["scene"], r["mode"], r["rep"])].append(r)
lines = []
for scene in ["bunny", "elephant"]:
    for mode in ["spectral", "rgb"]:
        one = [r for r in rows if (r["who"], r["scene"], r["mode"], r["threads"]) == ("specula", scene, mode, 1) and "tile_s" in r]
        two = [r for r in rows if (r["who"], r["scene"], r["mode"], r["threads"]) == ("specula", scene, mode, 2) and "tile_s" in r]
        pairs = [v for (sc, mo, _), v in P.items() if (sc, mo) == (scene, mode) and len(v) == 2]
        if not one or not two:
            continue
        s1, s2 = med([r["s"] for r in one]), med([r["s"] for r in two])
        t1, t2 = med([r["tile_s"] for r in one]), med([r["tile_s"] for r in two])
        b1, b2 = med([r["busy"] for r in one]), med([r["busy"] for r in two])
        st2 = med([r["setup_s"] for r in two])
        if pairs:
            tp = med([r["tile_s"] for v in pairs for r in v])
            sp = med([max(r["s"] for r in v) for v in pairs])
            proc = f"{tp / t1:.3f} | {2 * s1 / sp:.2f}×"
        else:
            proc = "– | –"
        lines.append(f"| {scene} | {mode} | {s1 / s2:.2f}× | {b1:.3f}; {b2:.3f} | {1e3 * st2:.1f} | {t2 / t1:.3f} | {proc} |")
if lines:
    print("\nspecula's thread scaling taken apart (medians): scaling = 2 × (busy 2T ÷ busy 1T) ÷ (tile time 2T ÷ 1T)\n")
    print("| scene | mode | scaling 1→2 | busy: 1T; 2T | set-up at 2T, ms | tile time: 2T ÷ 1T | two 1T processes: tile time ÷ 1T alone | two 1T processes: scaling |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(lines))
