"""Robustness of the paper's Case 1 from Python, on the flexsweep engine.

1. Run the Monte Carlo sweep `sweeps/robust_mc.toml` (10,000 plants around Table 1 with the
   paper's noise and 0.1 s torque delay) and find its worst plant.
2. Re-run that plant on the truth tier (Hermite FEM + error-controlled RK4) and plot e/rho.
3. Run the margin of `sweeps/margin_case1.toml`: how far the +-20 % box can grow before a plant
   in it leaves the envelope.

    pip install ./python matplotlib      # once, from the repository root
    python examples/python/robust_case1.py [--samples N] [--budget B]

Writes `robust_case1_worst.png` (with matplotlib installed) in the current folder.
"""

import argparse
import time
from pathlib import Path

import flexsweep

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=None, help="plants of the sweep (default: the file's 10,000)")
    ap.add_argument("--budget", type=int, default=None, help="instance-runs per margin scale (default: the file's)")
    ap.add_argument("--backend", default="auto")
    a = ap.parse_args()

    # 1. The sweep, as a dict edited in Python: the file's sections, parsed by tomllib.
    import tomllib

    spec = tomllib.loads((ROOT / "sweeps" / "robust_mc.toml").read_text())
    if a.samples:
        spec["random"]["samples"] = a.samples
    spec["sweep"].pop("trajectories", None)
    t0 = time.time()
    df = flexsweep.run(spec, backend=a.backend)
    print(f"{len(df)} plants in {time.time() - t0:.1f} s; "
          f"{int((df['first_violation_s'].notna()).sum())} leave the envelope")
    worst = df.loc[df["max_e_over_rho"].idxmax()]
    plant = {k: float(worst[k]) for k in ("plant.l", "plant.ei", "plant.rho_m", "plant.ih")}
    print(f"worst plant: max |e|/rho = {worst['max_e_over_rho']:.4f} at {plant}")

    # 2. That plant on the truth tier, with the sweep's noise and delay.
    und = {k: v for k, v in spec["base"].items() if k.startswith("und.")}
    sim = flexsweep.simulate(1, "ppc", "truth", numerics=spec["numerics"], **plant, **und)
    print(f"truth tier: {sim}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        ax = sim.plot()
        ax.figure.savefig("robust_case1_worst.png", dpi=120)
        print("wrote robust_case1_worst.png")
    except ImportError:
        print("(matplotlib is not installed: no figure)")

    # 3. The margin of the Case 1 gains over the +-20 % box, delay and noise ranges included.
    t0 = time.time()
    m = flexsweep.margin(ROOT / "sweeps" / "margin_case1.toml", backend=a.backend, budget=a.budget)
    j = m.joint
    print(f"joint margin: s in [{j['s_lo']:.3f}, {j['s_hi'] if j['s_hi'] is None else round(j['s_hi'], 3)}] "
          f"({time.time() - t0:.1f} s)")
    for p in m.parameters:
        print(f"  {p['label']}: s in [{p['s_lo']:.3f}, {p['s_hi']}]")


if __name__ == "__main__":
    main()
