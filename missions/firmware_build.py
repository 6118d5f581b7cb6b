"""Build the firmware's host targets with its Makefile (``make -C firmware TARGET``).

``build_law()`` gives the host shared library of the C law (``firmware/build/
libquadhil_law.so``), building it when it is missing or older than its sources (make decides);
``c_compiler()`` says whether this machine can build C at all (tests skip without one).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[1] / "firmware"
LAW_LIB = FIRMWARE / "build" / "libquadhil_law.so"


class FirmwareBuildError(RuntimeError):
    """``make`` failed; the message carries the tail of its output."""


def c_compiler() -> str | None:
    """Path of the C compiler make will use ($CC, else cc), or None when there is none."""
    return shutil.which(os.environ.get("CC", "cc")) or None


def build(target: str, *, timeout_s: float = 300.0) -> None:
    """``make -C firmware TARGET``; raises FirmwareBuildError with make's output on failure."""
    if shutil.which("make") is None:
        raise FirmwareBuildError("make is not installed: cannot build the firmware")
    proc = subprocess.run(
        ["make", "-C", str(FIRMWARE), "--no-print-directory", target],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-25:])
        raise FirmwareBuildError(f"make -C firmware {target} failed ({proc.returncode}):\n{tail}")


def build_law() -> Path:
    """The C law's host shared library, built if needed."""
    build("law")
    return LAW_LIB
