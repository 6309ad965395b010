"""Shared fixtures: the repository, the CLI binary built beside the package (`cargo build
--release`, as the README's test command does first), and a CPU backend for every call (the
GPU is exercised by `conform`, which needs an adapter: lavapipe counts)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def cli_path() -> Path:
    """The release binary the Rust tests use; FLEXSWEEP_BIN overrides it."""
    env = os.environ.get("FLEXSWEEP_BIN")
    if env:
        return Path(env)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "flexsweep"


@pytest.fixture(scope="session")
def cli():
    """Runs the flexsweep binary, failing the test with its output when it fails."""
    exe = cli_path()
    if not exe.is_file():
        pytest.fail(f"{exe} is missing: build it first (cargo build --release)")

    def run(*args, check=True):
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            pytest.fail(f"flexsweep {' '.join(map(str, args))} failed:\n{r.stdout}\n{r.stderr}")
        return r

    return run


@pytest.fixture
def sweeps():
    return ROOT / "sweeps"


@pytest.fixture(autouse=True)
def _runtime_dir(monkeypatch):
    # wgpu's Vulkan loader wants a runtime folder; CI machines may have none.
    if not os.environ.get("XDG_RUNTIME_DIR"):
        monkeypatch.setenv("XDG_RUNTIME_DIR", "/tmp")

