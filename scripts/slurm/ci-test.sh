#!/usr/bin/env bash
# A real one-node SLURM cluster (Debian's slurmctld, slurmd, munge; no
# systemd), a sweep submitted as job arrays through scripts/slurm/sweep.sbatch,
# and a check that each array's union of results is exactly the unsharded run
# (same ids, no duplicates, every value bit for bit): `--array=1-3` (ids not
# starting at 0) and `--array=0-8:4` (a stepped array). Then a task SIGTERMed
# by `scancel` mid-run exits 75 with its solved work kept, and a resubmission
# finishes it. Needs root (apt, daemons as root). Run by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "== installing slurmctld slurmd slurm-client munge"
    sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge >/dev/null
fi
cargo build --release -q --bin bumpsweep --example compare_runs
bin=$root/target/release/bumpsweep
compare=$root/target/release/examples/compare_runs

tmp=$(mktemp -d /tmp/bumpsweep-slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
    rm -rf "$tmp"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# munge: key 0400, socket directory reachable (o+x on it and its parents).
mkdir -p "$tmp/munge"
chmod 755 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged -F --force --socket="$tmp/munge/munge.socket.2" --key-file="$tmp/munge/munge.key" \
    --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
    --log-file="$tmp/munge/munged.log" >"$tmp/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$tmp/munge/munge.socket.2" ] && break; sleep 0.1; done

mkdir -p "$tmp/state" "$tmp/spool"
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=bumpsweep-ci
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket.2
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SchedulerParameters=sched_interval=1
NodeName=ci-node NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo) State=UNKNOWN
PartitionName=ci Nodes=ci-node Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -D -f "$SLURM_CONF" >"$tmp/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N ci-node -f "$SLURM_CONF" >"$tmp/slurmd.out" 2>&1 &
pids+=($!)

up=""
for _ in $(seq 120); do
    if timeout 5 scontrol ping 2>/dev/null | grep -q UP && timeout 5 sinfo -h -o %T 2>/dev/null | grep -qx idle; then
        up=1
        break
    fi
    sleep 0.5
done
if [ -z "$up" ]; then
    echo "SLURM did not come up" >&2
    tail -20 "$tmp"/*.out "$tmp"/*.log >&2 || true
    exit 1
fi
echo "== SLURM $(sinfo -V) up: node $(sinfo -h -o '%N %T %c CPUs')"

# The sweep: 4 lateral positions x 3 body masses x 60 heights (12 groups).
sweep=$tmp/sweep.toml
cp sweeps/tbeam-20m.toml "$sweep"
cat >>"$sweep" <<'TOML'

[sweep]
"bump.lateral" = [1.1, 1.9, 2.7, 3.5]
"vehicle.body_mass" = [20000.0, 28000.0, 36000.0]
"bump.height" = { from = 0.0, to = 0.25, count = 60 }
TOML
"$bin" run "$sweep" --out "$tmp/whole" --threads 2 --quiet >/dev/null

submit() { # array, sweep, out dir
    if ! timeout 300 sbatch --wait --quiet --array="$1" --cpus-per-task=1 --chdir="$tmp" \
        --output="$tmp/task-%A_%a.out" --export=ALL,BUMPSWEEP="$bin" \
        "$root/scripts/slurm/sweep.sbatch" "$2" "$3"; then
        echo "sbatch --array=$1 failed; task outputs:" >&2
        tail -n 5 "$tmp"/task-*.out >&2
        exit 1
    fi
    rm -f "$tmp"/task-*.out
}
for array in 1-3 0-8:4; do
    out=$tmp/array-${array//[:\-]/_}
    echo "== sbatch --array=$array"
    submit "$array" "$sweep" "$out"
    ls "$out/summary"
    "$compare" "$tmp/whole" "$out"
done

# A job cancelled mid-run (scancel: SIGTERM, then SIGKILL after KillWait, as at the time limit): exit 75, the manifest
# says interrupted, the solved scenarios are on disk; resubmitting finishes.
big=$tmp/big.toml
cp sweeps/tbeam-20m.toml "$big"
cat >>"$big" <<'TOML'

[sweep]
"bump.lateral" = { from = 1.1, to = 3.5, count = 25 }
"vehicle.body_mass" = { from = 20000.0, to = 36000.0, count = 20 }
"bump.height" = { from = 0.0, to = 0.25, count = 100 }
TOML
"$bin" run "$big" --out "$tmp/big-whole" --threads 2 --quiet >/dev/null
job=$(sbatch --parsable --array=0-1 --cpus-per-task=1 --chdir="$tmp" --output="$tmp/big-%A_%a.out" \
    --export=ALL,BUMPSWEEP="$bin" "$root/scripts/slurm/sweep.sbatch" "$big" "$tmp/big")
for _ in $(seq 200); do
    [ -n "$(squeue -h -j "$job" -t R 2>/dev/null)" ] && [ -f "$tmp/big/manifest.shard=1-of-2.json" ] && break
    sleep 0.05
done
sleep 1
timeout 10 scancel "$job"
for _ in $(seq 200); do [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break; sleep 0.1; done
sleep 2 # slurmstepd outlives squeue by ~2 s
grep -h "interrupted" "$tmp"/big-*.out || { echo "no task reported an interruption" >&2; cat "$tmp"/big-*.out >&2; exit 1; }
grep -l '"state": "interrupted"' "$tmp"/big/manifest*.json
echo "== resubmitting the cancelled array"
submit 0-1 "$big" "$tmp/big"
"$compare" "$tmp/big-whole" "$tmp/big"
echo "== SLURM: all checks passed"
