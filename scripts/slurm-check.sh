#!/usr/bin/env bash
# Opt-in check of the Slurm job-array example (sweeps/README.md, "Across machines: shards") on a
# real single-node Slurm: starts munged, slurmctld and slurmd (Debian's slurm-wlm, installed when
# missing) in a temporary folder, without systemd; submits scripts/slurm/flexsweep-array.sbatch as
# a 3-task array on a small sweep (CPU backend, no GPU gres), submits it again (every task must
# resume and find its shard complete), merges the shards and compares metrics.csv byte for byte
# with an unsharded run. Prints PASS or FAIL; stops the daemons it started and removes its folder
# (FLEXSWEEP_SLURM_KEEP=1 keeps the folder; FLEXSWEEP_SLURM_TASKS sets the array size, 3;
# FLEXSWEEP_BIN a prebuilt binary instead of cargo build --release). Run from anywhere:
#   bash scripts/slurm-check.sh
# Needs root or sudo for the install only; the daemons run as the current user.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
TASKS="${FLEXSWEEP_SLURM_TASKS:-3}"
t0=$(date +%s)

say() { echo "slurm-check: $*"; }

# --- Slurm and munge, installed when missing ------------------------------------------------
# The Debian packages' daemons live in /usr/sbin, not always on a non-root PATH.
export PATH="$PATH:/usr/sbin:/sbin"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
  || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  say "installing slurm-wlm (and munge)"
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq slurm-wlm munge >/dev/null
fi

# --- the flexsweep binary -------------------------------------------------------------------
if [ -z "${FLEXSWEEP_BIN:-}" ]; then
  say "building flexsweep (cargo build --release)"
  (cd "$repo" && cargo build --release --quiet)
  FLEXSWEEP_BIN="$repo/target/release/flexsweep"
fi
FLEXSWEEP_BIN="$(cd "$(dirname "$FLEXSWEEP_BIN")" && pwd)/$(basename "$FLEXSWEEP_BIN")"
[ -x "$FLEXSWEEP_BIN" ] || { say "FAIL: no flexsweep binary at $FLEXSWEEP_BIN"; exit 1; }

# --- the temporary cluster ------------------------------------------------------------------
T="$(mktemp -d -t flexsweep-slurm.XXXXXX)"
# munged requires every directory above its socket to be searchable by all.
chmod 755 "$T"
mkdir -p "$T/munge/etc" "$T/munge/run" "$T/slurm/state" "$T/slurm/spool" "$T/slurm/log" \
  "$T/job-logs" "$T/results"
chmod 700 "$T/munge/etc"
chmod 755 "$T/munge" "$T/munge/run"
pids=()
waiter=""
status=1

logs() {
  # The daemons' own logs, then what they wrote before opening them, then the jobs' output.
  for f in "$T"/munge/etc/munged.log "$T"/slurm/log/*.log "$T"/munge/etc/munged.out \
    "$T"/slurm/log/*.out "$T"/job-logs/*; do
    [ -f "$f" ] || continue
    n=60
    case "$f" in *.out) n=15 ;; esac
    echo "----- ${f#"$T"/} (last $n lines)"
    tail -n "$n" "$f"
  done
}

cleanup() {
  set +e
  if [ "$status" != 0 ]; then
    logs
    say "FAIL (after $(($(date +%s) - t0)) s)"
  fi
  # Jobs still queued or running (an interrupted check): cancel them, let slurmd end them.
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ] \
    && [ -n "$(squeue --noheader 2>/dev/null)" ]; then
    scancel --quiet --user="$(id -un)" >/dev/null 2>&1
    for _ in $(seq 100); do [ -z "$(squeue --noheader 2>/dev/null)" ] && break; sleep 0.1; done
  fi
  if [ -n "$waiter" ]; then kill "$waiter" 2>/dev/null; wait "$waiter" 2>/dev/null; fi
  # Stop the daemons started here, by their ids, newest first.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[$i]}" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
  done
  if [ "${FLEXSWEEP_SLURM_KEEP:-0}" = 1 ]; then say "kept $T"; else rm -rf "$T"; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# munge: its own key, socket, pid, log and seed files.
dd if=/dev/urandom of="$T/munge/etc/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge/etc/munge.key"
sock="$T/munge/run/munge.socket"
munged --foreground --key-file="$T/munge/etc/munge.key" --socket="$sock" \
  --pid-file="$T/munge/run/munged.pid" --log-file="$T/munge/etc/munged.log" \
  --seed-file="$T/munge/etc/munged.seed" >"$T/munge/etc/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.1; done
munge -S "$sock" -n | unmunge -S "$sock" >/dev/null || { say "munge does not work"; exit 1; }

# Two free TCP ports (never Slurm's 6817/6818, which a real installation may hold).
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
for _ in $(seq 50); do
  ctld_port=$((20000 + RANDOM % 20000)); slurmd_port=$((ctld_port + 1))
  port_free "$ctld_port" && port_free "$slurmd_port" && break
done

host="$(hostname -s)"
user="$(id -un)"
cpus="$(nproc)"
# Half the physical memory, in MiB: safely below what slurmd finds, or the node is drained.
mem=$(($(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 2048))
export SLURM_CONF="$T/slurm/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=flexsweep-check
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$T/slurm/state
SlurmdSpoolDir=$T/slurm/spool
SlurmctldPidFile=$T/slurm/slurmctld.pid
SlurmdPidFile=$T/slurm/slurmd.pid
SlurmctldLogFile=$T/slurm/log/slurmctld.log
SlurmdLogFile=$T/slurm/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

say "starting slurmctld and slurmd ($host, $cpus CPUs, ports $ctld_port/$slurmd_port)"
slurmctld -D -i >"$T/slurm/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N "$host" >"$T/slurm/log/slurmd.out" 2>&1 &
pids+=($!)
state=""
for _ in $(seq 120); do
  state="$(sinfo --noheader --nodes="$host" --format=%T 2>/dev/null || true)"
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || { say "the node is not idle after 60 s (state: '${state:-none}')"; exit 1; }

# --- the sweep: robust_mc's shape, small ----------------------------------------------------
sweep="$T/slurm_check.toml"
cat >"$sweep" <<'EOF'
# sweeps/robust_mc.toml, small: 400 random plants, a 20 s horizon, batches of 50.
[sweep]
name = "slurm_check"
seed = 2019
batch_size = 50
trajectories = [0, 1, 2, 200, 399]

[base]
case = 1
law = "ppc"
"und.noise_sine_amp" = 0.001
"und.noise_sine_freq" = 0.1
"und.noise_random_std" = 0.0005
"und.noise_random_interval_s" = 0.1
"und.torque_delay_s" = 0.1

[numerics]
horizon_s = 20.0

[random]
samples = 400
method = "latin_hypercube"
"plant.l" = { truncated_normal = [5.0, 0.3, 4.0, 6.0] }
"plant.ei" = { uniform = [96.0, 144.0] }
"plant.rho_m" = { uniform = [18.0, 22.0] }
"plant.ih" = { log_uniform = [320.0, 480.0] }
EOF

export FLEXSWEEP_SWEEP="$sweep" FLEXSWEEP_RESULTS="$T/results" FLEXSWEEP_BACKEND=cpu \
  FLEXSWEEP_PRECISION=f64 FLEXSWEEP_BIN
submit() {
  # --gres=none overrides the file's "#SBATCH --gres=gpu:1": this node has no GPU gres.
  # In the background, waited for: a signal to this script is handled at once.
  timeout 300 sbatch --wait --quiet --array="1-$TASKS" --gres=none --export=ALL --chdir="$T" \
    --output="$T/job-logs/$1-%A_%a.out" "$repo/scripts/slurm/flexsweep-array.sbatch" &
  waiter=$!
  local rc=0
  wait "$waiter" || rc=$?
  waiter=""
  return "$rc"
}
say "sbatch --wait --array=1-$TASKS (first submission)"
submit first || { say "the first array job failed"; exit 1; }
say "sbatch --wait --array=1-$TASKS again (every shard must resume, complete)"
submit again || { say "the re-submitted array job failed"; exit 1; }
for k in $(seq "$TASKS"); do
  grep -q "0 chunks run" "$T"/job-logs/again-*_"$k".out \
    || { say "shard $k did not resume as complete"; exit 1; }
done

"$FLEXSWEEP_BIN" run "$sweep" --out "$T/unsharded" --backend cpu --precision f64 --quiet
shards=()
for k in $(seq "$TASKS"); do shards+=("$T/results/shard-$k"); done
"$FLEXSWEEP_BIN" merge "${shards[@]}" --out "$T/merged"
cmp "$T/unsharded/metrics.csv" "$T/merged/metrics.csv" \
  || { say "merged metrics.csv differs from the unsharded run's"; exit 1; }
diff -r "$T/unsharded/trajectories" "$T/merged/trajectories" >/dev/null \
  || { say "merged trajectories differ from the unsharded run's"; exit 1; }
rows=$(($(wc -l <"$T/merged/metrics.csv") - 1))
status=0
say "PASS: $TASKS Slurm array tasks (submitted twice, resumed), merged: metrics.csv ($rows rows)" \
  "and trajectories byte-identical to the unsharded run's ($(($(date +%s) - t0)) s)"
