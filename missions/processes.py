"""Child processes the runner starts (plant, vehicle, QEMU, plot workers): tied to the
runner's life, and stopped cleanly."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys


def die_with_parent() -> None:
    """In the child before exec (``preexec_fn``): get SIGKILL when the parent dies (Linux
    PR_SET_PDEATHSIG), so a runner killed with SIGKILL leaves no child behind."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)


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
