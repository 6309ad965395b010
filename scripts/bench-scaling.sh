#!/usr/bin/env bash
# How the CPU backend scales (issue 28, item 4): instance-steps/s of `flexsweep bench` (the modal
# kernel, the bench sweep: Case 1 gains over random plants, UND on every other instance) from 10^3
# to 10^6 instances and from 1 thread to every core, both precisions. Prints a Markdown table and
# writes the figure OUT.svg (instance-steps/s against instances, a line per threads x precision).
#
# usage: scripts/bench-scaling.sh [OUT (scaling)] [HORIZON_S (40)] [INSTANCES (1000,10000,100000,1000000)]
# Builds the release binary. 10^6 instances take minutes per thread count and about 6 GB of memory
# (bench keeps every instance's state); run it on a quiet machine.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-scaling}
horizon=${2:-40}
sizes=${3:-1000,10000,100000,1000000}
cargo build --release --quiet
bin=target/release/flexsweep
cores=$(nproc)
threads="1"
t=2
while [ "$t" -lt "$cores" ]; do threads="$threads $t"; t=$((t * 2)); done
[ "$cores" -gt 1 ] && threads="$threads $cores"

rows=$(mktemp)
trap 'rm -f "$rows"' EXIT
for t in $threads; do
  echo "bench-scaling: $t thread(s)" >&2
  RAYON_NUM_THREADS=$t "$bin" bench --instances "$sizes" --horizon "$horizon" --schemes modal \
    --backends cpu --precisions f64,f32 --repeat 1 --cpu-max-instances 0 |
    awk -F'|' -v t="$t" '/^\| modal/ { gsub(/ /, "", $5); gsub(/ /, "", $6); gsub(/ /, "", $10);
      print t, $5, $6, $10 }' >>"$rows"
done

model=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
flags=$(grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -x -E 'avx2|fma|avx512f' | tr '\n' ' ')
echo "Machine: $model, $cores CPUs, ISA: ${flags:-none of avx2/fma/avx512f}; horizon $horizon s"
echo
echo "| threads | precision | instances | instance-steps/s | per thread |"
echo "|---:|---|---:|---:|---:|"
awk '{ printf "| %s | %s | %s | %.3e | %.3e |\n", $1, $2, $3, $4, $4 / $1 }' "$rows"

python3 - "$rows" "$out.svg" "$model" <<'EOF'
# The figure: log10(instances) against instance-steps/s, one polyline per threads x precision.
import math, sys
rows = [l.split() for l in open(sys.argv[1]) if l.strip()]
series = {}
for t, prec, n, rate in rows:
    series.setdefault((int(t), prec), []).append((int(n), float(rate)))
W, H, L, B = 640, 400, 80, 50
xs = [math.log10(n) for s in series.values() for n, _ in s]
ymax = max(r for s in series.values() for _, r in s) * 1.1
x0, x1 = min(xs), max(xs) if max(xs) > min(xs) else min(xs) + 1
X = lambda n: L + (math.log10(n) - x0) / (x1 - x0) * (W - L - 20)
Y = lambda r: H - B - r / ymax * (H - B - 30)
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<text x="{W/2}" y="18" text-anchor="middle">CPU backend scaling ({sys.argv[3]})</text>',
       f'<line x1="{L}" y1="{H-B}" x2="{W-20}" y2="{H-B}" stroke="black"/>',
       f'<line x1="{L}" y1="{H-B}" x2="{L}" y2="30" stroke="black"/>',
       f'<text x="{W/2}" y="{H-12}" text-anchor="middle">instances</text>',
       f'<text x="16" y="{H/2}" transform="rotate(-90 16 {H/2})" text-anchor="middle">instance-steps/s</text>']
for e in range(int(x0), int(x1) + 1):
    out.append(f'<text x="{X(10**e)}" y="{H-B+16}" text-anchor="middle">1e{e}</text>')
for k in range(0, 6):
    r = ymax * k / 5
    out.append(f'<text x="{L-6}" y="{Y(r)+4}" text-anchor="end">{r:.1e}</text>')
colors = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f']
for i, ((t, prec), pts) in enumerate(sorted(series.items())):
    c = colors[i % len(colors)]
    dash = '' if prec == 'f64' else ' stroke-dasharray="6 3"'
    path = ' '.join(f'{X(n):.1f},{Y(r):.1f}' for n, r in sorted(pts))
    out.append(f'<polyline points="{path}" fill="none" stroke="{c}" stroke-width="2"{dash}/>')
    out.append(f'<text x="{W-150}" y="{40+16*i}" fill="{c}">{t} thread(s), {prec}</text>')
out.append('</svg>')
open(sys.argv[2], 'w').write('\n'.join(out) + '\n')
EOF
echo
echo "Figure: $out.svg"
