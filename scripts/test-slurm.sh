#!/usr/bin/env bash
# A render cut into parts on a real scheduler: starts a single-node Slurm cluster on this
# machine (munged, slurmctld and slurmd on localhost, a generated slurm.conf, everything under
# one temporary folder), submits a 4-part render of the built-in scene and its merge with
# scripts/slurm/submit.sh (an array job, and the merge with --dependency=afterok), waits for
# them, and checks that the merged image is the single render's, byte for byte. Stops the
# daemons and removes the folder on every exit, also on a failure.
#
# Needs root (the daemons run as root) and Debian's slurm-wlm and munge, which it installs with
# apt-get when missing. SPECULA names the program (default: target/release/specula, built).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
timeout_s=${SLURM_TEST_TIMEOUT:-180}
say() { echo "test-slurm: $*"; }

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  say "installing slurm-wlm and munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi
if [ -z "${SPECULA:-}" ]; then
  cargo build --release --locked -q
  SPECULA=$root/target/release/specula
fi
export SPECULA

T=$(mktemp -d /tmp/specula-slurm.XXXXXX)
chmod 755 "$T"
pids=()
cleanup() {
  status=$?
  if [ "$status" -ne 0 ]; then
    for log in "$T"/*.log "$T"/out/*.log; do
      [ -f "$log" ] && { echo "--- $log"; tail -n 15 "$log"; }
    done
  fi
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  rm -rf "$T"
  exit "$status"
}
trap cleanup EXIT

# munge: a key of its own, its socket in the folder.
mungekey --create --keyfile="$T/munge.key" 2>/dev/null ||
  dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 600 "$T/munge.key"
munged --force --foreground --key-file="$T/munge.key" --socket="$T/munge.socket" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munged.seed" \
  >"$T/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$T/munge.socket" ] && break; sleep 0.1; done
[ -S "$T/munge.socket" ] || { say "munged did not start"; exit 1; }

# slurm.conf: this host as the controller and the only node, ports of this run's own.
host=$(hostname -s)
cpus=$(nproc)
port=$((20000 + $$ % 20000))
mkdir -p "$T/ctld" "$T/spool" "$T/out"
cat >"$T/slurm.conf" <<EOF
ClusterName=specula-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge.socket
CredType=cred/munge
StateSaveLocation=$T/ctld
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >"$T/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >"$T/slurmd.out" 2>&1 &
pids+=($!)
say "cluster: $host, $cpus CPUs, slurmctld on port $port"
for _ in $(seq 100); do
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.3
done
[ "$state" = idle ] || { say "the node is not idle: '$state'"; exit 1; }
say "node $host idle"

# The render: 4 parts and the merge through the scheduler, and the same render in one piece.
args=(--size 96x64 --spp 20 --accel bvh)
scene=$root/models/default.toml
submitted=$(SBATCH_OPTIONS="--chdir=$T" scripts/slurm/submit.sh "$scene" "$T/out" 4 "$T/merged.exr" "${args[@]}")
say "$submitted"
array=$(sed -n 's/^array job \([0-9]*\), merge job \([0-9]*\)$/\1/p' <<<"$submitted")
merge=$(sed -n 's/^array job \([0-9]*\), merge job \([0-9]*\)$/\2/p' <<<"$submitted")
[ -n "$array" ] && [ -n "$merge" ] || { say "no job ids in: $submitted"; exit 1; }
"$SPECULA" render "$scene" -q "${args[@]}" -o "$T/single.exr"

deadline=$(($(date +%s) + timeout_s))
while [ -n "$(squeue -h -j "$array,$merge" 2>/dev/null)" ]; do
  if [ "$(date +%s)" -ge "$deadline" ]; then
    squeue
    say "the jobs did not finish within ${timeout_s} s"
    exit 1
  fi
  sleep 1
done
# One line a job: its id (array tasks as ID_K), name, state and exit code.
states=$( (scontrol -o show job "$array"; scontrol -o show job "$merge") 2>/dev/null |
  awk '{ for (i = 1; i <= NF; i++) { split($i, kv, "="); f[kv[1]] = kv[2] }
         id = f["JobId"]; if (f["ArrayTaskId"] != "") id = f["ArrayJobId"] "_" f["ArrayTaskId"]
         print id, f["JobName"], f["JobState"], "exit", f["ExitCode"]; delete f }' | sort)
sed 's/^/test-slurm: job /' <<<"$states"
if [ "$(grep -c ' COMPLETED exit 0:0$' <<<"$states")" -ne 5 ]; then
  say "not every job completed"
  exit 1
fi
ls "$T/out"/part-*-of-4.exr | sed "s|^$T/|test-slurm: state |"
cmp "$T/merged.exr" "$T/single.exr"
say "merged image of 4 parts == single render ($(stat -c %s "$T/merged.exr") bytes, identical)"
echo "1 passed, 0 failed"
