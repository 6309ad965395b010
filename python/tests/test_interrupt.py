"""Ctrl-C during `run` raises KeyboardInterrupt after the chunk in flight, with the chunks done
kept in `out`; the next `run` into `out` resumes and completes."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import flexsweep


def sweep(samples: int) -> dict:
    return {
        "sweep": {"name": "py_big"},
        "base": {"case": 1, "law": "ppc"},
        "random": {"samples": samples, "seed": 3, "plant.l": {"uniform": [4.0, 6.0]}},
        "numerics": {"horizon_s": 100.0},
    }


def sized_for_this_machine(seconds: float) -> dict:
    """A sweep of about `seconds` of work here: `run` checkpoints chunks of about 5 s of work
    (the first is 64 instances), so ~12 s leaves chunks to run after the stop on any machine."""
    t = time.perf_counter()
    flexsweep.run(sweep(512), backend="cpu", progress=False)
    rate = 512 / (time.perf_counter() - t)
    return sweep(max(2000, int(seconds * rate)))

CHILD = textwrap.dedent(
    """
    import sys, flexsweep
    spec, out = eval(sys.argv[1]), sys.argv[2]
    def progress(done, total):
        if done > 0:
            print("started", flush=True)
    try:
        flexsweep.run(spec, out=out, backend="cpu", progress=progress)
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    """
)


def test_ctrl_c_keeps_the_work_and_the_next_run_resumes(tmp_path):
    out = tmp_path / "big"
    big = sized_for_this_machine(12.0)
    n = big["random"]["samples"]
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, repr(big), str(out)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "XDG_RUNTIME_DIR": os.environ.get("XDG_RUNTIME_DIR", "/tmp")},
    )
    assert child.stdout.readline().strip() == "started"
    child.send_signal(signal.SIGINT)
    rest, _ = child.communicate(timeout=120)
    assert child.returncode == 0
    assert rest.split()[-1] == "interrupted", rest
    parts = list((out / "parts").glob("*"))
    assert parts, "the chunks done were not kept"
    assert not (out / "metrics.csv").exists()
    seen = []
    df = flexsweep.run(big, out=out, backend="cpu", progress=lambda d, t: seen.append((d, t)))
    assert len(df) == n
    # Resumed: the first report already counts the kept chunks.
    assert 0 < seen[0][0] < n, seen[:3]
