#!/usr/bin/env bash
# The GPU check for a machine with an NVIDIA GPU, in one call of under 10 minutes: the adapter,
# `conform` at 4096 instances in both precisions, `bench` up to 10^6 instances at a 200 s horizon,
# and a 10^6-instance robustness sweep. Every table goes to one folder.
#
#   bash scripts/device-check.sh [OUT]        (OUT defaults to $OUT, else ./device-check)
#
# It needs a release binary (build it first where there is a registry: `cargo build --release`)
# and a Vulkan loader and ICD. A loader can travel beside it: put libvulkan.so.1 in
# shared/vulkan/ (e.g. unpacked from Debian's libvulkan1) and it is put on LD_LIBRARY_PATH.
#
# Sizes can be lowered to try the script elsewhere (lavapipe, a small GPU):
#   BENCH_SIZES=1000,10000 ROBUST_SAMPLES=20000 CONFORM_INSTANCES=512 bash scripts/device-check.sh
# Each step has its own time limit (seconds: CONFORM_LIMIT, BENCH_LIMIT, ROBUST_LIMIT) and a step
# that fails or runs out is recorded in status.txt; the later steps still run.
set -u
cd "$(dirname "$0")/.."
out="${1:-${OUT:-device-check}}"
mkdir -p "$out"
bin="${FLEXSWEEP_BIN:-target/release/flexsweep}"
bench_sizes="${BENCH_SIZES:-10000,100000,1000000}"
robust_samples="${ROBUST_SAMPLES:-1000000}"
conform_instances="${CONFORM_INSTANCES:-4096}"
status="$out/status.txt"
: > "$status"

step() { # name limit_s command...
    local name="$1" limit="$2"
    shift 2
    local t0=$SECONDS
    timeout "$limit" "$@" > "$out/$name.txt" 2>&1
    local rc=$?
    echo "$name: exit $rc in $((SECONDS - t0)) s" | tee -a "$status"
}

if [ ! -x "$bin" ]; then
    echo "no binary at $bin: run cargo build --release first (or set FLEXSWEEP_BIN)" | tee -a "$status"
    exit 1
fi
if [ -e shared/vulkan/libvulkan.so.1 ]; then
    export LD_LIBRARY_PATH="$PWD/shared/vulkan${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi

{
    echo "## date"; date -u
    echo "## Vulkan ICDs"; ls /usr/share/vulkan/icd.d /etc/vulkan/icd.d 2>&1
    echo "## loader and driver libraries"; ldconfig -p 2>/dev/null | grep -i -e vulkan -e nvidia
    echo "## nvidia-smi"; nvidia-smi 2>&1 | head -20
    echo "## CPU"; nproc; grep -m1 "model name" /proc/cpuinfo
} > "$out/machine.txt" 2>&1

step devices 60 "$bin" devices
# conform exits 1 on FAIL; its table says which quantity.
step conform 150 "$bin" conform --instances "$conform_instances" --precision both --horizon 20 --scheme both
step bench "${BENCH_LIMIT:-240}" "$bin" bench --instances "$bench_sizes" --horizon 200 --backends gpu,cpu --cpu-max-instances 10000 --repeat 1

# The robustness sweep: sweeps/robust_mc.toml (noise, delay, random plants) at $robust_samples
# samples, no trajectories, in batches of up to 2^18 instances (a GPU needs many threads; its 2048
# suit the CPU); metrics.csv stays out of $out (10^6 rows), its summary goes in.
work="$(mktemp -d)"
sed -e "s/^samples = .*/samples = $robust_samples/" -e "s/^trajectories = .*/trajectories = []/" \
    -e "s/^batch_size = .*/batch_size = 262144/" sweeps/robust_mc.toml > "$work/robust.toml"
step robust "${ROBUST_LIMIT:-200}" "$bin" run "$work/robust.toml" --out "$work/robust" --backend gpu --quiet
cp "$work/robust/summary.md" "$out/robust-summary.md" 2>/dev/null
cp "$work/robust/run.toml" "$out/robust-run.toml" 2>/dev/null
rm -rf "$work"

echo "tables in $out: machine.txt devices.txt conform.txt bench.txt robust.txt robust-summary.md status.txt"
cat "$status"
