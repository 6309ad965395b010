"""flexsweep from Python: sweeps, simulations, falsification, margins and gain searches of a
flexible spacecraft (a rigid hub with two Euler-Bernoulli beams) under prescribed-performance
boundary control, on the same engine as the ``flexsweep`` command.

Every function runs the library code of the command of the same name; the engine releases the
GIL while it works. Ctrl-C raises ``KeyboardInterrupt`` after the chunk in flight (``run`` keeps
the chunks already written in ``out``, and the next ``run`` with the same ``out`` resumes).
Parameter names are the sweep keys (``"plant.ei"``, ``"law.k1"``, ``"und.torque_delay_s"``), so
dicts round-trip with TOML spec files (``sweeps/README.md`` lists them).

Specs (``spec``) are a path to a TOML file, TOML text, or a dict of sections, as in the files::

    df = flexsweep.run({"base": {"case": 1, "law": "ppc"},
                        "axes": {"law.k1": [10.0, 20.0, 40.0]},
                        "numerics": {"horizon_s": 60.0}})
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _flexsweep
from ._flexsweep import (
    BackendError,
    FlexsweepError,
    ParameterError,
    RefusedError,
    SpecError,
)

__all__ = [
    "run",
    "simulate",
    "falsify",
    "margin",
    "search",
    "modes",
    "conform",
    "to_toml",
    "Simulation",
    "FalsifyResult",
    "MarginResult",
    "SearchResult",
    "FlexsweepError",
    "SpecError",
    "ParameterError",
    "RefusedError",
    "BackendError",
    "__version__",
]

__version__: str = _flexsweep.version()

Spec = Union[str, "os.PathLike[str]", Mapping[str, Any]]
Progress = Union[bool, Callable[[int, int], Any]]


def to_toml(spec: Mapping[str, Any]) -> str:
    """A dict of sections (``{"base": {...}, "axes": {...}}``) as TOML text."""
    return _flexsweep.to_toml(dict(spec))


def _source(spec: Spec) -> tuple:
    """(text or path, is_path, label) of a spec: a path, TOML text, or a dict."""
    if isinstance(spec, Mapping):
        return to_toml(spec), False, "<dict>"
    if isinstance(spec, os.PathLike):
        return os.fspath(spec), True, os.fspath(spec)
    if isinstance(spec, str):
        if "\n" not in spec and "=" not in spec:
            return spec, True, spec
        return spec, False, "<string>"
    raise TypeError(f"spec: expected a path, TOML text or a dict, not {type(spec).__name__}")


def _spec_file(spec: Spec, folder: str, name: str) -> Path:
    """A spec as a file: its own path, or the text (or dict) written to ``folder/name``."""
    text, is_path, _ = _source(spec)
    if is_path:
        return Path(text)
    p = Path(folder) / name
    p.write_text(text)
    return p


class _Progress:
    """The engine's progress as a tqdm bar (when tqdm is installed) or a line on stderr, or a
    user's callback ``progress(done, total)``; messages (notes, warnings, status) on stderr."""

    def __init__(self, progress: Progress, what: str):
        self.user = progress if callable(progress) else None
        self.show = progress is True
        self.bar = None
        self.what = what

    def __call__(self, done: int, total: int) -> None:
        if self.user is not None:
            self.user(done, total)
            return
        if not self.show or total == 0:
            return
        if self.bar is None:
            try:
                from tqdm.auto import tqdm  # type: ignore

                self.bar = tqdm(total=total, desc=self.what, unit="inst")
            except ImportError:
                self.bar = False
        if self.bar:
            self.bar.update(done - self.bar.n)
        else:
            print(f"\r{self.what}: {done}/{total}", end="", file=sys.stderr, flush=True)

    def callback(self) -> Optional["_Progress"]:
        """Itself when it shows or forwards progress, else None (the engine then never calls)."""
        return self if (self.user is not None or self.show) else None

    def log(self, kind: str, text: str) -> None:
        if kind == "warning":
            import warnings

            warnings.warn(text, RuntimeWarning, stacklevel=2)
        elif self.show and kind in ("note", "status"):
            print(f"{kind}: {text}" if kind == "note" else text, file=sys.stderr)

    def close(self) -> None:
        if self.bar:
            self.bar.close()
        elif self.show and self.bar is False:
            print(file=sys.stderr)


def _frame(names: List[str], data: Dict[str, Any], units: Dict[str, str], frame: bool):
    """A results table as a pandas DataFrame (units in ``df.attrs["units"]``), or, without pandas
    (or with ``frame=False``), a dict of numpy arrays. Text columns are categoricals (no Python
    object per row)."""
    try:
        import pandas as pd  # type: ignore
    except ImportError:
        pd = None
    if pd is None or not frame:
        cols = {}
        for n in names:
            v = data[n]
            cols[n] = np.asarray(v[1])[v[0]] if isinstance(v, tuple) else v
        return cols
    cols = {}
    for n in names:
        v = data[n]
        cols[n] = pd.Categorical.from_codes(v[0], categories=v[1]) if isinstance(v, tuple) else v
    df = pd.DataFrame(cols, copy=False)
    df.attrs["units"] = dict(units)
    return df


def _table(path: Path, frame: bool = True):
    names, data, units = _flexsweep.read_table(os.fspath(path))
    return _frame(names, data, units, frame)


def run(
    spec: Spec,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    backend: str = "auto",
    precision: str = "f64",
    progress: Progress = True,
):
    """Runs a sweep and returns its ``metrics.csv`` table.

    ``spec``: a sweep file's path, its TOML text, or a dict of its sections. ``out``: the results
    folder to write (as ``flexsweep run --out``); a folder holding an interrupted run of the same
    sweep is resumed (``--resume``). Without ``out`` the run goes to a temporary folder, removed
    after. ``backend``: ``"auto"`` (a hardware GPU if there is one, else the CPU), ``"gpu"`` or
    ``"cpu"``; ``precision``: ``"f64"`` or ``"f32"``. ``progress``: ``True`` (a tqdm bar when tqdm
    is installed, else a line on stderr), ``False``, or a callable ``progress(done, total)``.

    Returns a pandas DataFrame, one row per instance, the columns of ``metrics.csv`` (units in
    ``df.attrs["units"]``); without pandas a dict of numpy arrays. Raises ``SpecError`` (with the
    file, line and key), ``ParameterError``, ``RefusedError``, ``BackendError``; Ctrl-C raises
    ``KeyboardInterrupt`` after the chunk in flight, the chunks done kept in ``out``.
    """
    source, is_path, label = _source(spec)
    p = _Progress(progress, "run")
    with tempfile.TemporaryDirectory(prefix="flexsweep-run-") as tmp:
        folder = Path(out) if out is not None else Path(tmp) / "run"
        try:
            _flexsweep.run_sweep(
                source, is_path, label, os.fspath(folder), backend, precision, p.callback(), p.log
            )
        finally:
            p.close()
        return _table(folder / "metrics.csv")


class Simulation:
    """One instance's run: the decimated trajectory as numpy arrays and the metrics.

    ``t`` (s), ``theta`` (rad), ``omega`` (rad/s), ``e`` (rad), ``rho`` (rad), ``w_tip`` (m),
    ``tau`` (N m), ``f`` (N): the columns of ``simulate``'s ``trajectory.csv``. ``metrics``: the
    metrics by name (``None`` where a metric has no value, e.g. no first violation).
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    e: np.ndarray
    rho: np.ndarray
    w_tip: np.ndarray
    tau: np.ndarray
    f: np.ndarray

    def __init__(self, raw: Dict[str, Any], tier: str, params: Dict[str, Any]):
        self.trajectory: np.ndarray = raw["trajectory"]
        self.columns: List[str] = list(raw["columns"])
        self.units: Dict[str, str] = dict(zip(raw["columns"], raw["units"]))
        for k, name in enumerate(self.columns):
            setattr(self, name, self.trajectory[:, k])
        self.metrics: Dict[str, Optional[float]] = dict(raw["metrics"])
        self.metrics_fields: Dict[str, str] = dict(raw["metrics_fields"])
        self.tier = tier
        self.params = params

    def __repr__(self) -> str:
        m = self.metrics
        return (
            f"Simulation({self.tier} tier, {len(self.t)} samples to t = {self.t[-1]:g} s: "
            f"max |e|/rho = {m['max_e_over_rho']:.4f}, settling {m['settling_time_s']:.2f} s)"
        )

    def plot(self, ax=None):
        """e/rho against t, with the envelope's +-1, through matplotlib (when installed)."""
        import matplotlib.pyplot as plt  # type: ignore

        if ax is None:
            _, ax = plt.subplots()
        ax.plot(self.t, self.e / self.rho, label="e / rho")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhline(-1.0, color="k", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("e / rho")
        ax.set_title(f"{self.params.get('law', 'ppc')} law, {self.tier} tier")
        ax.legend()
        return ax


def _one_instance(case: int, law: str, und: bool, params: Mapping[str, Any], numerics) -> str:
    base: Dict[str, Any] = {"case": case, "law": law}
    if und:
        base["und"] = True
    base.update(params)
    doc: Dict[str, Any] = {"sweep": {"name": "python"}, "base": base}
    if numerics:
        doc["numerics"] = dict(numerics)
    return to_toml(doc)


def simulate(
    case: int = 1,
    law: str = "ppc",
    tier: str = "kernel",
    *,
    und: bool = False,
    numerics: Optional[Mapping[str, Any]] = None,
    backend: str = "auto",
    precision: str = "f64",
    truth_elements: Optional[int] = None,
    **params: Any,
) -> Simulation:
    """One instance, as ``flexsweep simulate``: the paper's ``case`` (1 or 2) and ``law``
    (``"ppc"`` or ``"pid"``), with ``und=True`` the paper's UND plant, noise and delay, and any
    parameter by its sweep key (``simulate(**{"plant.ei": 130.0, "und.torque_delay_s": 0.05})``).
    ``tier``: ``"kernel"`` (the sweep kernels' scheme on ``backend``) or ``"truth"`` (Hermite FEM
    + error-controlled RK4, f64, with ``truth_elements`` elements, default 8). ``numerics``: the
    ``[numerics]`` keys of sweep files (``{"horizon_s": 60.0, "dt": 0.02}``).
    """
    text = _one_instance(case, law, und, params, numerics)
    raw = _flexsweep.simulate(text, "<simulate>", tier, backend, precision, truth_elements)
    return Simulation(raw, tier, {"case": case, "law": law, "und": und, **params})


def modes(count: int = 5, **plant: float) -> np.ndarray:
    """The first ``count`` elastic natural frequencies (rad/s) of the plant: Table 1's, with any
    ``plant.*`` key changed (``modes(**{"plant.l": 6.0, "plant.ei": 144.0})``), from the
    clamped-free beam-with-hub frequency equation."""
    text = _one_instance(1, "ppc", False, plant, None)
    return _flexsweep.modes(text, "<modes>", count)


class FalsifyResult:
    """What ``falsify`` found: the worst point of the box (``worst``, by key), its objective,
    the truth tier's value there, every evaluation (``evaluations``, a DataFrame), the witness as
    a sweep file (``to_toml()``) and the report (``report_md``)."""

    def __init__(self, raw: Dict[str, Any], folder: Path):
        self.objective: str = raw["objective"]
        self.worst: Dict[str, float] = dict(raw["worst_point"])
        self.worst_objective: float = raw["worst_objective"]
        self.truth_objective: Optional[float] = raw["truth_objective"]
        self.falsify_runs: int = raw["falsify_runs"]
        self.mc_runs: int = raw["mc_runs"]
        self.worst_mc_objective: Optional[float] = raw["worst_mc_objective"]
        self.evaluations = _table(folder / "evaluations.csv")
        self._toml = (folder / "worst.toml").read_text()
        self.report_md: str = (folder / "falsify.md").read_text()

    def to_toml(self) -> str:
        """The witness as a sweep file (``worst.toml``): ``flexsweep run`` reproduces it."""
        return self._toml

    def __repr__(self) -> str:
        return f"FalsifyResult(worst {self.objective} = {self.worst_objective:.4f} at {self.worst})"


class MarginResult:
    """How far the box can grow (scale ``s`` of its half-widths) before a plant in it violates:
    ``joint`` (and ``joint_mc`` by Monte Carlo) and ``parameters`` (one per axis), each a dict
    with ``s_lo`` (passes) and ``s_hi`` (a violation found; ``None`` when none was)."""

    def __init__(self, raw: Dict[str, Any], folder: Path):
        self.nominal: float = raw["nominal"]
        self.joint: Dict[str, Any] = dict(raw["joint"])
        self.joint_mc: Optional[Dict[str, Any]] = raw["joint_mc"]
        self.parameters: List[Dict[str, Any]] = list(raw["parameters"])
        self.report_md: str = (folder / "margin.md").read_text()

    def to_toml(self) -> str:
        """The margins as TOML (a ``[joint]`` table and one ``[[parameters]]`` entry per axis)."""
        doc: Dict[str, Any] = {"nominal": self.nominal, "joint": _no_none(self.joint)}
        if self.joint_mc is not None:
            doc["joint_mc"] = _no_none(self.joint_mc)
        doc["parameters"] = [_no_none(p) for p in self.parameters]
        return to_toml(doc)

    def __repr__(self) -> str:
        return f"MarginResult(joint s in [{self.joint['s_lo']}, {self.joint['s_hi']}])"


def _no_none(d: Mapping[str, Any]) -> Dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None}


class SearchResult:
    """What ``search`` found: the best robustly feasible gains (``best``, by key, or ``None``),
    every candidate (``candidates``), the Pareto front (``pareto``), the truth-tier verification
    on fresh samples (``verification``), the chosen gains' falsified worst case
    (``falsified_worst``), ``best.toml`` (``to_toml()``) and the report (``report_md``)."""

    def __init__(self, raw: Dict[str, Any], folder: Path):
        self.best: Optional[Dict[str, float]] = raw["best"]
        self.instance_runs: int = raw["instance_runs"]
        self.verification: Optional[Dict[str, Any]] = raw["verification"]
        self.falsified_worst: Optional[Dict[str, Any]] = raw["falsified_worst"]
        self.candidates = _table(folder / "candidates.csv")
        pareto = folder / "pareto.csv"
        self.pareto = _table(pareto) if pareto.is_file() else None
        best = folder / "best.toml"
        self._toml = best.read_text() if best.is_file() else None
        self.report_md: str = (folder / "search.md").read_text()

    def to_toml(self) -> Optional[str]:
        """``best.toml``: a sweep file with the chosen gains over fresh samples of the set."""
        return self._toml

    def __repr__(self) -> str:
        return f"SearchResult(best {self.best}, {self.instance_runs} instance-runs)"


def _in_folder(kind: str, spec: Spec, out, run: Callable[[Path, Path], Dict[str, Any]], make):
    """Runs a folder-writing command on ``spec`` into ``out`` (or a temporary folder) and reads
    its results back."""
    with tempfile.TemporaryDirectory(prefix=f"flexsweep-{kind}-") as tmp:
        path = _spec_file(spec, tmp, f"{kind}.toml")
        folder = Path(out) if out is not None else Path(tmp) / kind
        return make(run(path, folder), folder)


def falsify(
    spec: Spec,
    out=None,
    backend: str = "auto",
    precision: str = "f64",
    budget: Optional[int] = None,
    overwrite: bool = False,
    progress: Progress = False,
) -> FalsifyResult:
    """The worst case of fixed gains over an uncertainty box, as ``flexsweep falsify`` (its spec
    file: ``[falsify]``, ``[base]``, ``[box]``, ``[numerics]``)."""
    p = _Progress(progress, "falsify")
    return _in_folder(
        "falsify",
        spec,
        out,
        lambda path, folder: _flexsweep.falsify(
            os.fspath(path), os.fspath(folder), backend, precision, budget, overwrite, p.callback(), p.log
        ),
        FalsifyResult,
    )


def margin(
    spec: Spec,
    out=None,
    backend: str = "auto",
    precision: str = "f64",
    budget: Optional[int] = None,
    overwrite: bool = False,
    progress: Progress = False,
) -> MarginResult:
    """How far an uncertainty box of fixed gains can grow before a plant in it violates, as
    ``flexsweep margin`` (its spec file: ``[falsify]``, ``[margin]``, ``[base]``, ``[box]``)."""
    p = _Progress(progress, "margin")
    return _in_folder(
        "margin",
        spec,
        out,
        lambda path, folder: _flexsweep.margin(
            os.fspath(path), os.fspath(folder), backend, precision, budget, overwrite, p.callback(), p.log
        ),
        MarginResult,
    )


def search(
    spec: Spec,
    out=None,
    backend: str = "auto",
    precision: str = "f64",
    overwrite: bool = False,
    generations: Optional[int] = None,
    population: Optional[int] = None,
    samples: Optional[int] = None,
    defend: Optional[int] = None,
    progress: Progress = False,
) -> SearchResult:
    """Gains that keep e(t) inside rho(t) on every plant of an uncertainty set, and the best for
    an objective, as ``flexsweep search`` (the keywords override the file's budget)."""
    p = _Progress(progress, "search")
    return _in_folder(
        "search",
        spec,
        out,
        lambda path, folder: _flexsweep.search(
            os.fspath(path),
            os.fspath(folder),
            backend,
            precision,
            overwrite,
            generations,
            population,
            samples,
            defend,
            p,
            p.log,
        ),
        SearchResult,
    )


def conform(instances: int = 64, seed: int = 1, precision: str = "f64", horizon_s: float = 20.0):
    """The conformance table of the modal kernel, as ``flexsweep conform``: ``instances`` random
    instances on the GPU (lavapipe counts) and on the CPU mirror, compared quantity by quantity
    against the documented tolerances. Returns a DataFrame (``attrs["passed"]``), or without
    pandas a dict with ``passed`` and the ``quantities`` rows. Raises ``BackendError`` without a
    GPU adapter."""
    raw = _flexsweep.conform(instances, seed, precision, horizon_s)
    try:
        import pandas as pd  # type: ignore
    except ImportError:
        return raw
    df = pd.DataFrame(raw["quantities"])
    df.attrs.update({k: raw[k] for k in ("passed", "kernel", "precision", "instances")})
    return df
