"""`flexsweep.simulate` equals `flexsweep simulate --out` (trajectory and metrics), on both
tiers; `modes` follows the frequency equation's scaling."""

import csv

import numpy as np
import pytest

import flexsweep


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.mark.parametrize("tier", ["kernel", "truth"])
def test_simulate_equals_the_cli(tmp_path, cli, tier):
    args = ["simulate", "--tier", tier, "--case", "2", "--law", "pid", "--und", "--ei", "130",
            "--torque-delay-s", "0.07", "--horizon", "15", "--backend", "cpu", "--out", tmp_path / "c"]
    cli(*args)
    s = flexsweep.simulate(2, "pid", tier, und=True, numerics={"horizon_s": 15.0}, backend="cpu",
                           **{"plant.ei": 130.0, "und.torque_delay_s": 0.07})
    head, rows = read(tmp_path / "c" / "trajectory.csv")
    assert head == s.columns == ["t", "theta", "omega", "e", "rho", "w_tip", "tau", "f"]
    want = np.array([[float(x) for x in r] for r in rows])
    assert s.trajectory.shape == want.shape
    # trajectory.csv holds 10 significant digits ({:.9e}): equal to that rounding.
    np.testing.assert_allclose(s.trajectory, want, rtol=6e-10, atol=0.0)
    np.testing.assert_array_equal(s.t, s.trajectory[:, 0])
    mh, mrows = read(tmp_path / "c" / "metrics.csv")
    for k, name in enumerate(mh):
        if name in s.metrics_fields:
            assert s.metrics_fields[name] == mrows[0][k], name
    assert s.metrics["max_e_over_rho"] == pytest.approx(float(mrows[0][mh.index("max_e_over_rho")]), rel=1e-10)


def test_modes_scale_with_the_square_root_of_the_rigidity():
    # omega = sigma^2 sqrt(EI / (rho_m l^4)) with sigma from a frequency equation free of EI:
    # 4x the rigidity doubles every frequency.
    w = flexsweep.modes(4)
    w4 = flexsweep.modes(4, **{"plant.ei": 480.0})
    assert np.all(np.diff(w) > 0) and w[0] > 0
    np.testing.assert_allclose(w4, 2.0 * w, rtol=1e-12)
