"""The emulated Cortex-M4F board: build the firmware image and run it in QEMU's mps2-an386.

``QemuBoard`` starts ``qemu-system-arm -M mps2-an386 -nographic -monitor none -kernel IMAGE
-serial pty -serial pty -serial file:CONSOLE`` (UART0 = HIL link, UART1 = ground link, UART2 =
the board's console with its budget lines), reads QEMU's ``char device redirected to
/dev/pts/N`` lines for the two pseudo-terminals, and stops QEMU (SIGTERM, then SIGKILL) on
close. Under ``icount_shift`` N QEMU advances virtual time 2^N ns per guest instruction
(``-icount shift=N``), which makes the console's cycle counts instruction counts
(``missions.qemu_budget``).

The toolchain (``arm-none-eabi-gcc``, newlib, ``qemu-system-arm``) comes from Debian:
``apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm``.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

from missions.processes import die_with_parent, terminate

REPO = Path(__file__).resolve().parents[1]
FIRMWARE = REPO / "firmware"
BOARD_MK = FIRMWARE / "boards" / "mps2_an386" / "board.mk"
BUILD_DIR = FIRMWARE / "build" / "mps2_an386"
MACHINE = "mps2-an386"
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm", "make")
APT_PACKAGES = "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
DEFAULT_ICOUNT_SHIFT = 5  # 32 ns a guest instruction: 31 MIPS of virtual time
_PTY_LINE = re.compile(r"char device redirected to (/dev/pts/\d+)")
VEHICLE_NAME = f"firmware on QEMU {MACHINE}"


class QemuBoardError(RuntimeError):
    """The image could not be built or QEMU not started; the message says why."""


def toolchain_missing() -> str | None:
    """None when the arm toolchain and QEMU are installed, else one line naming what is missing."""
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    if not missing:
        return None
    return f"arm toolchain missing ({', '.join(missing)}): apt-get install {APT_PACKAGES}"


def build_image(target: str = "mps2-selftest", build_dir: Path = BUILD_DIR) -> Path:
    """``make`` one image of the board (board.mk target) and return the ELF's path."""
    images = {"mps2-selftest": "selftest.elf", "mps2": "quadhil-fw.elf"}
    if target not in images:
        raise QemuBoardError(f"unknown image target {target!r}; one of {sorted(images)}")
    why = toolchain_missing()
    if why:
        raise QemuBoardError(why)
    run_make(["-f", str(BOARD_MK), target, f"MPS2_BUILD={build_dir}"], f"image {target}")
    return build_dir / images[target]


def run_make(args: list[str], what: str) -> None:
    """``make -C firmware ARGS``; QemuBoardError with the output's tail when it fails."""
    proc = subprocess.run(
        ["make", "--no-print-directory", *args],
        cwd=FIRMWARE,
        capture_output=True,
        text=True,
        timeout=900,
    )
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-25:])
        raise QemuBoardError(f"building the {MACHINE} {what} failed:\n{tail}")


class QemuBoard:
    """One running QEMU mps2-an386 with the image; ``hil_device`` / ``ground_device`` are its
    UART0 / UART1 pseudo-terminals. A context manager: leaving it stops QEMU."""

    def __init__(
        self,
        image: Path,
        console_path: Path,
        log_path: Path | None = None,
        icount_shift: int | None = DEFAULT_ICOUNT_SHIFT,
        start_timeout_s: float = 20.0,
    ):
        self.image = Path(image)
        if not self.image.is_file():
            raise QemuBoardError(f"{self.image}: no such firmware image (build it first)")
        self.console_path = Path(console_path)
        self.icount_shift = icount_shift
        self.argv = [
            "qemu-system-arm",
            "-M",
            MACHINE,
            "-nographic",
            "-monitor",
            "none",
            "-kernel",
            str(self.image),
            "-serial",
            "pty",
            "-serial",
            "pty",
            "-serial",
            f"file:{self.console_path}",
        ]
        if icount_shift is not None:
            self.argv += ["-icount", f"shift={icount_shift},sleep=on"]
        self.lines: list[str] = []
        self._log_path = log_path
        self._ptys: list[str] = []
        self._found = threading.Event()
        self._popen = subprocess.Popen(
            self.argv,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
            bufsize=1,
            start_new_session=True,
            preexec_fn=die_with_parent,
        )
        self._reader = threading.Thread(target=self._pump, name="qemu-output", daemon=True)
        self._reader.start()
        if not self._found.wait(start_timeout_s) or len(self._ptys) < 2:
            self.close()
            raise QemuBoardError(
                f"QEMU {MACHINE} did not report its two serial pseudo-terminals within "
                f"{start_timeout_s:g} s: {' '.join(self.argv)}\n" + "\n".join(self.lines[-10:])
            )
        self.hil_device, self.ground_device = self._ptys[:2]

    def _pump(self) -> None:
        log = open(self._log_path, "w", encoding="utf-8") if self._log_path else None  # noqa: SIM115
        try:
            for line in self._popen.stdout:
                line = line.rstrip("\n")
                self.lines.append(line)
                if log:
                    log.write(line + "\n")
                    log.flush()
                m = _PTY_LINE.search(line)
                if m:
                    self._ptys.append(m.group(1))
                    if len(self._ptys) == 2:
                        self._found.set()
        finally:
            self._found.set()  # QEMU exited before both lines: the waiter sees too few
            if log:
                log.close()

    @property
    def pid(self) -> int:
        return self._popen.pid

    def poll(self) -> int | None:
        """QEMU's exit status, None while it runs."""
        return self._popen.poll()

    def exit_description(self) -> str:
        """How QEMU ended, for error messages (``killed by SIGKILL``, ``exited with status 1``)."""
        rc = self._popen.poll()
        if rc is None:
            return "still running"
        if rc < 0:
            with contextlib.suppress(ValueError):
                return f"killed by {signal.Signals(-rc).name}"
        return f"exited with status {rc}"

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop QEMU: SIGTERM (it exits at once), then SIGKILL to its process group."""
        terminate(self._popen, timeout_s)
        self._reader.join(timeout=2.0)

    def __enter__(self) -> QemuBoard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def wait_for_console(path: Path, prefix: str, timeout_s: float) -> str | None:
    """The first console line starting with ``prefix`` within ``timeout_s``, else None."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with contextlib.suppress(FileNotFoundError):
            for line in Path(path).read_text(encoding="ascii", errors="replace").splitlines():
                if line.startswith(prefix):
                    return line
        time.sleep(0.05)
    return None
