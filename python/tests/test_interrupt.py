"""Ctrl-C during `run` raises KeyboardInterrupt after the chunk in flight, with the chunks done
kept in `out`; the next `run` into `out` resumes and completes."""

import os
import signal
import subprocess
import sys
import textwrap

import flexsweep

# Enough work for a few chunks (each about 5 s of work at most; the first is 64 instances).
BIG = {
    "sweep": {"name": "py_big"},
    "base": {"case": 1, "law": "ppc"},
    "random": {"samples": 12000, "seed": 3, "plant.l": {"uniform": [4.0, 6.0]}},
    "numerics": {"horizon_s": 100.0},
}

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
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, repr(BIG), str(out)],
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
    df = flexsweep.run(BIG, out=out, backend="cpu", progress=lambda d, t: seen.append((d, t)))
    assert len(df) == 12000
    # Resumed: the first report already counts the kept chunks.
    assert seen[0][0] > 0, seen[:3]
