# Signatures of the Rust extension (python/src/lib.rs); `tests/test_stubs.py` checks that every
# function the extension has is here with the same parameters, and nothing else.
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

class FlexsweepError(Exception): ...
class SpecError(FlexsweepError): ...
class ParameterError(FlexsweepError): ...
class RefusedError(FlexsweepError): ...
class BackendError(FlexsweepError): ...

ProgressCallback = Callable[[int, int], Any]
LogCallback = Callable[[str, str], Any]

def run_sweep(
    source: str,
    is_path: bool,
    label: str,
    out: str,
    backend: str = "auto",
    precision: str = "f64",
    progress: Optional[ProgressCallback] = None,
    log: Optional[LogCallback] = None,
) -> Dict[str, Any]: ...
def read_table(path: str) -> Tuple[List[str], Dict[str, Any], Dict[str, str]]: ...
def simulate(
    source: str,
    label: str,
    tier: str = "kernel",
    backend: str = "auto",
    precision: str = "f64",
    truth_elements: Optional[int] = None,
) -> Dict[str, Any]: ...
def falsify(
    path: str,
    out: str,
    backend: str = "auto",
    precision: str = "f64",
    budget: Optional[int] = None,
    overwrite: bool = False,
    progress: Optional[ProgressCallback] = None,
    log: Optional[LogCallback] = None,
) -> Dict[str, Any]: ...
def margin(
    path: str,
    out: str,
    backend: str = "auto",
    precision: str = "f64",
    budget: Optional[int] = None,
    overwrite: bool = False,
    progress: Optional[ProgressCallback] = None,
    log: Optional[LogCallback] = None,
) -> Dict[str, Any]: ...
def search(
    path: str,
    out: str,
    backend: str = "auto",
    precision: str = "f64",
    overwrite: bool = False,
    generations: Optional[int] = None,
    population: Optional[int] = None,
    samples: Optional[int] = None,
    defend: Optional[int] = None,
    progress: Optional[ProgressCallback] = None,
    log: Optional[LogCallback] = None,
) -> Dict[str, Any]: ...
def modes(source: str, label: str, count: int = 5) -> np.ndarray: ...
def conform(
    instances: int = 64,
    seed: int = 1,
    precision: str = "f64",
    horizon_s: float = 20.0,
    log: Optional[LogCallback] = None,
) -> Dict[str, Any]: ...
def to_toml(spec: Any) -> str: ...
def version() -> str: ...
