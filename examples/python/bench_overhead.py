"""The Python API's overhead against the CLI on the same sweep, alternating in one run.

    python examples/python/bench_overhead.py [--samples 100000] [--horizon 40] [--rounds 2]

Times `flexsweep run SWEEP --out DIR --backend cpu --quiet` (the whole process) and
`flexsweep.run(SWEEP, out=DIR, backend="cpu", progress=False)` (the call, which also reads the
table back into a DataFrame), each into a fresh folder, and prints a table with the machine. On a
shared or loaded machine the two differ by the noise of the run; the last column times the
API's own extra work (reading metrics.csv back into columns) alone.
"""

import argparse
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import flexsweep

ROOT = Path(__file__).resolve().parents[2]


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--horizon", type=float, default=40.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "flexsweep"))
    a = ap.parse_args()
    spec = flexsweep.to_toml({
        "sweep": {"name": "overhead"},
        "base": {"case": 1, "law": "ppc", "und.noise_sine_amp": 0.001, "und.noise_sine_freq": 0.1},
        "random": {"samples": a.samples, "seed": 9, "plant.l": {"uniform": [4.0, 6.0]},
                   "plant.ei": {"uniform": [96.0, 144.0]}, "und.torque_delay_s": {"uniform": [0.0, 0.15]}},
        "numerics": {"horizon_s": a.horizon},
    })
    cli, api, read = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "overhead.toml"
        path.write_text(spec)
        for r in range(a.rounds):
            out = Path(tmp) / f"cli{r}"
            t = time.perf_counter()
            subprocess.run([a.bin, "run", str(path), "--out", str(out), "--backend", "cpu", "--quiet"], check=True)
            cli.append(time.perf_counter() - t)
            shutil.rmtree(out)
            out = Path(tmp) / f"api{r}"
            t = time.perf_counter()
            df = flexsweep.run(path, out=out, backend="cpu", progress=False)
            api.append(time.perf_counter() - t)
            assert len(df) == a.samples
            # The API's own work beyond the engine's: the table read back into columns.
            t = time.perf_counter()
            flexsweep._table(out / "metrics.csv")
            read.append(time.perf_counter() - t)
            shutil.rmtree(out)
    print(f"machine: {cpu_name()}, {os.cpu_count()} threads; {a.samples} instances, {a.horizon} s horizon, CPU backend")
    print("| run | CLI (whole process) s | Python flexsweep.run s | overhead | of it, the table read back s |")
    print("|---:|---:|---:|---:|---:|")
    for r, (c, p, t) in enumerate(zip(cli, api, read)):
        print(f"| {r + 1} | {c:.2f} | {p:.2f} | {100 * (p - c) / c:+.1f} % | {t:.2f} |")
    c, p, t = min(cli), min(api), min(read)
    print(f"| best | {c:.2f} | {p:.2f} | {100 * (p - c) / c:+.1f} % | {t:.2f} ({100 * t / c:.1f} % of the CLI's) |")


if __name__ == "__main__":
    main()
