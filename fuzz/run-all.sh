#!/usr/bin/env bash
# Runs every fuzz target for a fixed number of executions (default 1,000,000) and prints the
# libFuzzer summary of each. Needs cargo-fuzz; on a stable toolchain set RUSTC_BOOTSTRAP=1.
#   fuzz/run-all.sh [RUNS] [TARGET...]
# Corpora grow in fuzz/corpus/<target>/ (git-ignored), crashes land in fuzz/artifacts/<target>/;
# the script exits non-zero when any target stops on a finding.
# Seeds: fuzz/seeds/<target>/, the MPML test files, the scenes and meshes of tests/bad_inputs/.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
runs=${1:-1000000}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(mpml scene obj off)
export RUSTC_BOOTSTRAP=${RUSTC_BOOTSTRAP:-1}
cd "$here"
# -a: debug assertions (integer overflow checks) in the fuzzed code. FUZZ_BIN_DIR: use
# binaries built before (skips the build).
if [ -z "${FUZZ_BIN_DIR:-}" ]; then
  cargo fuzz build -O -a
fi
bin_dir="${FUZZ_BIN_DIR:-${CARGO_TARGET_DIR:-$here/target}/x86_64-unknown-linux-gnu/release}"
seed_dirs() {
  case "$1" in
    mpml) echo "$root/tests/data/mpml"; find "$root/tests/bad_inputs" -name '*.mpml' -printf '%h\n' | sort -u ;;
    scene) echo "$here/seeds/scene"; find "$root/tests/bad_inputs" -name 'scene.toml' -printf '%h\n' | sort -u ;;
    obj) echo "$here/seeds/obj" ;;
    off) echo "$here/seeds/off" ;;
  esac
}
failed=()
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  # Seed files are copied into the corpus (libFuzzer reads every file of a seed folder, and
  # the bad-input folders hold other files too).
  for d in $(seed_dirs "$t"); do
    case "$t" in
      mpml) find "$d" -maxdepth 1 -name '*.mpml' -exec cp -n {} "corpus/$t/" \; ;;
      scene) [ -f "$d/scene.toml" ] && cp -n "$d/scene.toml" "corpus/$t/seed-$(basename "$d").toml" || cp -n "$d"/* "corpus/$t/" ;;
      *) cp -n "$d"/* "corpus/$t/" ;;
    esac
  done
  if [ "$t" = obj ]; then
    find "$root/tests/bad_inputs" -name '*.obj' | while read -r f; do cp -n "$f" "corpus/obj/seed-$(basename "$(dirname "$f")").obj"; done
  fi
  if [ "$t" = off ]; then
    find "$root/tests/bad_inputs" -name '*.off' | while read -r f; do cp -n "$f" "corpus/off/seed-$(basename "$(dirname "$f")").off"; done
  fi
  dict=()
  [ -f "$t.dict" ] && dict=(-dict="$t.dict")
  max_len=4096
  [ "$t" = mpml ] && max_len=65536
  echo "== $t: $runs runs"
  start=$(date +%s)
  rc=0
  "$bin_dir/$t" "corpus/$t" "${dict[@]}" -runs="$runs" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="artifacts/$t/" -print_final_stats=1 >"artifacts/$t.log" 2>&1 || rc=$?
  grep -E '^(#[0-9]+ *DONE|Done|stat::|==[0-9]+==|SUMMARY|.*(panicked|deadly signal|out-of-memory|timeout))' "artifacts/$t.log" || true
  echo "   wall time $(( $(date +%s) - start )) s, exit status $rc"
  if [ "$rc" -ne 0 ]; then
    echo "== $t: the fuzzer stopped on a finding (exit $rc): fuzz/artifacts/$t/, log fuzz/artifacts/$t.log" >&2
    failed+=("$t")
  fi
done
if [ "${#failed[@]}" -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]}" >&2
  exit 1
fi
