"""Child processes the runner starts (plant, vehicle, QEMU, plot workers): tied to the
runner's life, their output logged and kept, and stopped cleanly; free ports for their links."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO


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


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port that is free on 127.0.0.1 right now (UDP or TCP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Proc:
    """A process this runner started: its name, its Popen, its log and output lines."""

    name: str
    popen: subprocess.Popen
    log_path: Path
    lines: list[str] = field(default_factory=list)
    reader: threading.Thread | None = None


def start_process(
    name: str,
    argv: list[str],
    log_path: Path,
    progress: TextIO | None,
    echo: Callable[[str], bool] | None = None,
) -> Proc:
    """Start ``argv`` in its own session (it dies with us), its output to ``log_path`` and
    kept in ``Proc.lines``; the lines ``echo`` approves are printed to ``progress`` too."""
    log = open(log_path, "w", encoding="utf-8")  # noqa: SIM115 (closed by the reader thread)
    env = dict(os.environ, PYTHONUNBUFFERED="1", MAVLINK20="1")
    popen = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env=env,
        text=True,
        bufsize=1,
        start_new_session=True,
        preexec_fn=die_with_parent,
    )
    proc = Proc(name, popen, log_path)

    def pump() -> None:
        with log:
            for line in popen.stdout:
                log.write(line)
                log.flush()
                proc.lines.append(line.rstrip("\n"))
                if echo is not None and echo(line) and progress is not None:
                    print(line.rstrip("\n"), file=progress, flush=True)

    proc.reader = threading.Thread(target=pump, name=f"{name}-output", daemon=True)
    proc.reader.start()
    return proc


def stop_process(proc: Proc | None, timeout_s: float = 5.0) -> int | None:
    """Stop a process we started: SIGTERM (clean stop, logs flushed), then SIGKILL."""
    if proc is None:
        return None
    rc = terminate(proc.popen, timeout_s)
    if proc.reader is not None:
        proc.reader.join(timeout=2.0)
    return rc


def exited(proc: Proc | None) -> Callable[[], str | None] | None:
    """For ``VehicleDriver(gone=)``: why ``proc`` is no more (None while it runs)."""
    if proc is None:
        return None
    return lambda: (None if proc.popen.poll() is None
                    else f"the {proc.name} exited with status {proc.popen.returncode}")


def tail(proc: Proc, n: int = 12) -> str:
    return "\n".join(f"  {proc.name}> {line}" for line in proc.lines[-n:])
