"""`falsify`, `margin` and `search` return result objects with the tables, the witness or the
best gains, and TOML that the CLI reads; `conform` on the GPU (lavapipe counts)."""

import os
import tomllib

import pytest

import flexsweep

FALSIFY = {
    "falsify": {"budget": 24, "population": 8, "mc_factor": 1},
    "base": {"case": 1, "law": "ppc"},
    "box": {"plant.l": [4.0, 6.0], "und.torque_delay_s": [0.0, 0.2]},
    "numerics": {"horizon_s": 20.0},
}


def test_falsify_returns_the_witness_and_its_toml_reproduces_it(tmp_path):
    r = flexsweep.falsify(FALSIFY, backend="cpu")
    assert set(r.worst) == {"plant.l", "und.torque_delay_s"}
    assert 4.0 <= r.worst["plant.l"] <= 6.0
    methods = r.evaluations["method"].astype(str)
    assert (methods == "falsify").sum() == r.falsify_runs
    # The Monte Carlo yardstick: mc_runs per seed.
    for m in set(methods) - {"falsify"}:
        assert m.startswith("monte_carlo") and (methods == m).sum() == r.mc_runs
    assert r.evaluations["objective_max_e_over_rho"].max() == pytest.approx(
        max(r.worst_objective, r.worst_mc_objective or 0.0), rel=1e-12
    )
    doc = tomllib.loads(r.to_toml())
    assert doc["base"]["plant.l"] == pytest.approx(r.worst["plant.l"], rel=1e-15)
    again = flexsweep.run(r.to_toml(), backend="cpu", progress=False)
    assert again["max_e_over_rho"].iloc[0] == pytest.approx(r.worst_objective, rel=1e-9)
    assert "Worst case found" in r.report_md


def test_margin_brackets_and_its_toml(tmp_path):
    spec = {
        "falsify": {"budget": 16, "population": 8},
        "margin": {"s_max": 2.0, "tolerance": 0.25, "per_parameter": "none", "monte_carlo": False},
        "base": {"case": 1, "law": "pid"},
        "box": {"plant.l": {"rel": 0.1}, "und.torque_delay_s": [0.0, 0.1]},
        "numerics": {"horizon_s": 10.0},
    }
    r = flexsweep.margin(spec, backend="cpu")
    j = r.joint
    assert j["s_lo"] >= 0.0 and (j["s_hi"] is None or j["s_hi"] >= j["s_lo"])
    assert tomllib.loads(r.to_toml())["joint"]["s_lo"] == j["s_lo"]


def test_search_returns_the_best_gains_and_a_sweep_of_them(tmp_path):
    spec = {
        "search": {"name": "py", "seed": 3, "generations": 2, "population": 8, "map_cells": 3},
        "gains": {"law.k1": [1.0, 40.0], "law.k3": [5.0, 600.0]},
        "base": {"case": 1, "law": "ppc"},
        "uncertainty": {"samples": 3, "verify_samples": 2, "plant.l": {"uniform": [4.5, 5.5]}},
        "numerics": {"horizon_s": 10.0},
    }
    out = tmp_path / "s"
    r = flexsweep.search(spec, out=out, backend="cpu")
    assert len(r.candidates) == 16
    assert (out / "search.md").is_file()
    if r.best is not None:
        assert set(r.best) == {"law.k1", "law.k3"}
        assert r.verification["samples"] == 2
        assert r.falsified_worst is not None and set(r.falsified_worst["point"]) == {"plant.l"}
        best = tomllib.loads(r.to_toml())
        assert best["base"]["law.k1"] == pytest.approx(r.best["law.k1"], rel=1e-12)


def test_conform_on_the_gpu():
    if os.environ.get("FLEXSWEEP_SKIP_GPU_TESTS") == "1":
        pytest.skip("FLEXSWEEP_SKIP_GPU_TESTS=1")
    df = flexsweep.conform(instances=8, horizon_s=5.0)
    assert df.attrs["passed"] is True, df
    assert {"max_e_over_rho", "t"} <= set(df["quantity"])
    assert (df["failures"] == 0).all()
