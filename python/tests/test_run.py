"""`flexsweep.run`: the DataFrame is the CLI's metrics.csv, the results folder the CLI's, and
without pandas the same columns come as numpy arrays."""

import csv
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import flexsweep

SMALL = {
    "sweep": {"name": "py_small"},
    "base": {"case": 1, "law": "ppc", "und.torque_delay_s": 0.05},
    "axes": {"law.k1": [10.0, 20.0], "plant.l": [4.5, 5.5]},
    "random": {"samples": 3, "seed": 5, "plant.ei": {"uniform": [100.0, 140.0]}},
    "numerics": {"horizon_s": 20.0},
}


def cells(path: Path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def test_dataframe_equals_the_cli_metrics_csv_byte_for_byte(tmp_path, cli, sweeps):
    spec = sweeps / "gains_k1_k3.toml"
    cli("run", spec, "--out", tmp_path / "cli", "--backend", "cpu", "--quiet")
    df = flexsweep.run(spec, out=tmp_path / "py", backend="cpu", progress=False)
    # The folder is the CLI's: same metrics.csv, byte for byte.
    assert (tmp_path / "py" / "metrics.csv").read_bytes() == (tmp_path / "cli" / "metrics.csv").read_bytes()
    header, rows = cells(tmp_path / "cli" / "metrics.csv")
    assert list(df.columns) == header and len(df) == len(rows)
    # Every cell: the CSV's text parses to the DataFrame's value exactly (floats round-trip).
    for k, name in enumerate(header):
        col = df[name]
        for i, row in enumerate(rows):
            v = col.iloc[i]
            if row[k] == "":
                assert isinstance(v, float) and math.isnan(v), (name, i)
            elif isinstance(v, str):
                assert v == row[k], (name, i)
            else:
                assert float(row[k]) == float(v), (name, i, row[k], v)
    assert df.attrs["units"]["tau_max_nm"] == "N m" and df.attrs["units"]["plant.ei"] == "N m^2"
    assert df["instance"].dtype == np.int64 and df["max_e_over_rho"].dtype == np.float64
    assert isinstance(df["law"].dtype, pd.CategoricalDtype)


def test_dict_and_toml_text_specs_give_the_same_table(tmp_path):
    a = flexsweep.run(SMALL, backend="cpu", progress=False)
    text = flexsweep.to_toml(SMALL)
    b = flexsweep.run(text, backend="cpu", progress=False)
    assert len(a) == 2 * 2 * 3
    pd.testing.assert_frame_equal(a, b)
    # The dict round-trips: the TOML text is a sweep file the CLI reads.
    assert 'plant.ei' in text and "[random]" in text


def test_without_pandas_the_columns_are_numpy_arrays(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_pandas(name, *a, **k):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("no pandas here")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    cols = flexsweep.run(SMALL, backend="cpu", progress=False)
    assert isinstance(cols, dict)
    assert cols["max_e_over_rho"].dtype == np.float64 and cols["max_e_over_rho"].shape == (12,)
    assert cols["law"].dtype.kind == "U" and set(cols["law"]) == {"ppc"}


def test_progress_reaches_a_callback_and_ends_at_the_total():
    seen = []
    flexsweep.run(SMALL, backend="cpu", progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1] == (12, 12)
    assert all(d <= t for d, t in seen)


def test_a_rerun_into_the_same_folder_resumes_and_keeps_the_results(tmp_path):
    out = tmp_path / "r"
    a = flexsweep.run(SMALL, out=out, backend="cpu", progress=False)
    first = (out / "metrics.csv").read_bytes()
    b = flexsweep.run(SMALL, out=out, backend="cpu", progress=False)
    assert (out / "metrics.csv").read_bytes() == first
    pd.testing.assert_frame_equal(a, b)
