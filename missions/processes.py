"""Stopping a child process the runner started (plant, vehicle, QEMU)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess


def terminate(p: subprocess.Popen, timeout_s: float = 5.0) -> int | None:
    """SIGTERM (a clean stop: logs flushed, summary written), then after ``timeout_s`` SIGKILL
    to its process group; returns its exit status."""
    if p.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout_s)
    return p.returncode
