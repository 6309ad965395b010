#!/usr/bin/env bash
# The engine beside its XLA peer, on the same work, in one run (issue 28's yardstick).
#
# The peer is `jax_modal.py` (a JAX/XLA implementation of flexsweep's own modal scheme, kept beside
# the spec: ../shared/peers/jax_modal.py from the project root, or the file PEER names). The
# workload: INSTANCES Case-1 instances (proposed law, paper gains, no noise, no delay) over random
# plants (l U(4.5, 5.5) m, EI U(100, 140) N m^2, Ih U(350, 450) kg m^2), 40 s, 8 modes, dt 0.04 s.
# flexsweep runs it first (`run --backend cpu`, timed as a whole process: start, setup, run, CSV);
# the peer then runs the very same plants (`--plants` on flexsweep's metrics.csv) and reports its
# run-only time (compile excluded) and its deviation from flexsweep's metrics. ROUNDS rounds
# alternate the two in each precision, so a machine's drift shows in both.
#
# usage: scripts/bench-peer.sh [INSTANCES (20000)] [ROUNDS (2)]
# Installs jax, scipy and numpy into target/peer-venv with pip on its first run (needs PyPI).
# Builds the release binary. Run it on a quiet machine; the table names the CPU it ran on.
set -euo pipefail
cd "$(dirname "$0")/.."
instances=${1:-20000}
rounds=${2:-2}
peer=${PEER:-../shared/peers/jax_modal.py}
[ -f "$peer" ] || { echo "bench-peer: no peer at $peer (set PEER=path/to/jax_modal.py)" >&2; exit 2; }

venv=target/peer-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import jax, scipy' 2>/dev/null; then
  echo "bench-peer: installing jax, scipy, numpy into $venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet jax scipy numpy
fi
cargo build --release --quiet
bin=target/release/flexsweep

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/peer.toml" <<EOF
# Issue 28's workload (scripts/bench-peer.sh).
[sweep]
name = "peer"
seed = 28

[base]
case = 1
law = "ppc"

[numerics]
horizon_s = 40.0
modes = 8
dt = 0.04

[random]
samples = $instances
"plant.l" = { uniform = [4.5, 5.5] }
"plant.ei" = { uniform = [100.0, 140.0] }
"plant.ih" = { uniform = [350.0, 450.0] }
EOF

now() { date +%s.%N; }
declare -A engine peer_run peer_dev
for round in $(seq "$rounds"); do
  for prec in f64 f32; do
    out="$work/run-$prec"
    rm -rf "$out"
    t0=$(now)
    "$bin" run "$work/peer.toml" --out "$out" --backend cpu --precision "$prec" --quiet >/dev/null
    t1=$(now)
    wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
    engine[$prec]+="$wall "
    line=$("$venv/bin/python" "$peer" 0 8 0.04 40 "$prec" --plants "$out/metrics.csv" 2>&1)
    run=$(grep -o ' run=[0-9.]*s' <<<"$line" | head -1 | tr -dc '0-9.')
    peer_run[$prec]+="$(printf '%.2f' "$run") "
    peer_dev[$prec]=$(grep -m1 'vs flexsweep' <<<"$line" | sed 's/^ *//' || true)
    echo "bench-peer: round $round $prec: flexsweep $wall s (whole process), peer run $run s" >&2
  done
done

model=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
flags=$(grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -x -E 'avx2|fma|avx512f' | tr '\n' ' ')
echo
echo "Machine: $model, $(nproc) CPUs, ISA: ${flags:-none of avx2/fma/avx512f}"
echo "Workload: $instances instances, 40 s, 8 modes, dt 0.04 s, Case 1 over random plants; $rounds alternating rounds"
echo
echo "| | f64 | f32 |"
echo "|---|---:|---:|"
echo "| flexsweep \`run --backend cpu\`, whole process, s | ${engine[f64]} | ${engine[f32]} |"
echo "| XLA peer, run only (compile excluded), s | ${peer_run[f64]} | ${peer_run[f32]} |"
echo
echo "Metrics, f64: ${peer_dev[f64]:-(no comparison line from the peer)}"
echo "Metrics, f32: ${peer_dev[f32]:-(no comparison line from the peer)}"
