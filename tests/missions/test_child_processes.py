"""Child processes tied to the runner's life (``missions.processes``)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PARENT = r"""
import os, signal, subprocess, sys
from missions.processes import die_with_parent
child = subprocess.Popen(["sleep", "60"], preexec_fn=die_with_parent)
print(child.pid, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except FileNotFoundError:
        return False
    return state != "Z"


def test_a_child_started_with_die_with_parent_dies_with_its_killed_parent():
    # GIVEN a parent that starts `sleep 60` with die_with_parent, then SIGKILLs itself
    out = subprocess.run([sys.executable, "-c", PARENT], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    pid = int(out.stdout.split()[0])
    # THEN the sleep is gone long before its 60 s (the kernel sends it SIGKILL)
    deadline = time.monotonic() + 30
    while _alive(pid):
        assert time.monotonic() < deadline, f"sleep {pid} outlived its killed parent"
        time.sleep(0.05)


def test_the_plot_workers_are_started_to_die_with_the_runner(monkeypatch):
    # GIVEN the plot workers' module with Popen recorded instead of run
    from missions import plot_process
    from missions.processes import die_with_parent

    calls = []

    class Recorded:
        def __init__(self, argv, **kw):
            calls.append(kw)

    monkeypatch.setattr(plot_process.subprocess, "Popen", Recorded)
    # WHEN the runner starts them  THEN each gets die_with_parent before exec
    plot_process.PlotWorkers(workers=2)
    assert len(calls) == 2 and all(kw["preexec_fn"] is die_with_parent for kw in calls)
