"""An ArduCopter SITL process on the JSON physics link: find the build, pick a free instance,
start it in a fresh working folder, stop it by its PID.

    build = find_build("../shared/ardupilot-sitl")        # bin/arducopter, params/copter.parm
    with ArduPilotSitl(build, workdir, speedup=100) as ap:  # instance chosen and locked
        ap.mavlink_url   # tcp:127.0.0.1:5760+10N (SERIAL0; SITL waits for it before it runs)
        ap.json_port     # 9002+10N: where SITL sends its servo packets

Ports of instance N (ArduPilot's SITL: ``SITL_cmdline.cpp`` adds 10·N to every base port):
TCP 5760 (SERIAL0), 5762, 5763 (SERIAL1/2), UDP 9002 (JSON physics), 9005 (IRLock).
Parallel runs (pytest workers, evaluate jobs) take an instance under an exclusive file lock
and check its ports are free, so two runs never share one. Each run starts in its own working
folder (SITL writes ``eeprom.bin``, its parameters, and ``logs/`` there; an old folder would
bring the last run's parameters back). The parameters are ArduPilot's ``copter.parm`` then
``missions/data/ardupilot_quadhil.parm`` (this vehicle's frame, motors, rates). Stopping is
SIGKILL by PID (the README of the build: nothing else to clean up), after which the
DataFlash log in ``logs/`` is complete up to its last write.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import socket
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

ENV_BUILD = "ARDUPILOT_SITL_BUILD"
OUR_PARAMS = Path(__file__).resolve().parent / "data" / "ardupilot_quadhil.parm"
INSTANCES = range(10, 100)  # 0..9 left to a user's own SITLs (sim_vehicle.py uses -I0 ...)
_TCP_BASES = (5760, 5762, 5763)
_UDP_BASES = (9002, 9005)


class SitlError(RuntimeError):
    """The ArduPilot build is missing or SITL could not be started; the message says why."""


@dataclass(frozen=True)
class ArduPilotBuild:
    """A prebuilt ArduCopter SITL: the binary and ArduPilot's copter defaults."""

    root: Path
    binary: Path
    copter_parm: Path


def find_build(path: str | os.PathLike | None = None) -> ArduPilotBuild:
    """The build at ``path`` (default: $ARDUPILOT_SITL_BUILD); raises SitlError naming what is
    missing."""
    raw = path if path is not None else os.environ.get(ENV_BUILD)
    if not raw:
        raise SitlError(f"no ArduPilot SITL build: pass --ardupilot-build DIR or set {ENV_BUILD}")
    root = Path(raw).expanduser().resolve()
    binary = root / "bin" / "arducopter"
    parm = root / "params" / "copter.parm"
    for p, what in ((binary, "the ArduCopter SITL binary"), (parm, "ArduPilot's copter.parm")):
        if not p.is_file():
            raise SitlError(f"ArduPilot build {root}: {p} ({what}) not found")
    if not os.access(binary, os.X_OK):
        raise SitlError(f"ArduPilot build {root}: {binary} is not executable")
    return ArduPilotBuild(root, binary, parm)


def _ports_free(n: int) -> bool:
    for bases, kind in ((_TCP_BASES, socket.SOCK_STREAM), (_UDP_BASES, socket.SOCK_DGRAM)):
        for base in bases:
            with socket.socket(socket.AF_INET, kind) as s:
                try:
                    s.bind(("127.0.0.1", base + 10 * n))
                except OSError:
                    return False
    return True


def claim_instance() -> tuple[int, int]:
    """(instance N, file descriptor of its lock): the first instance of ``INSTANCES`` whose lock
    is free and whose ports are free. Close the descriptor to release it."""
    lock_dir = Path(tempfile.gettempdir())
    for n in INSTANCES:
        fd = os.open(lock_dir / f"quadhil-ardupilot-I{n}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        if _ports_free(n):
            return n, fd
        os.close(fd)
    raise SitlError(f"no free ArduPilot SITL instance in {INSTANCES.start}..{INSTANCES.stop - 1}")


class ArduPilotSitl:
    """One ArduCopter SITL process (``--model JSON:127.0.0.1``) in ``workdir`` (created fresh;
    must not exist or be empty). Output goes to ``workdir/arducopter.log``."""

    def __init__(
        self,
        build: ArduPilotBuild,
        workdir: str | os.PathLike,
        *,
        speedup: float = 100.0,
        extra_params: tuple[Path, ...] = (),
    ):
        self.build = build
        self.workdir = Path(workdir)
        self.speedup = speedup
        self.params = (build.copter_parm, OUR_PARAMS, *extra_params)
        self.instance: int | None = None
        self._lock_fd: int | None = None
        self.popen: subprocess.Popen | None = None

    @property
    def mavlink_url(self) -> str:
        return f"tcp:127.0.0.1:{5760 + 10 * self.instance}"

    @property
    def json_port(self) -> int:
        return 9002 + 10 * self.instance

    @property
    def log_path(self) -> Path:
        return self.workdir / "arducopter.log"

    def dataflash_logs(self) -> list[Path]:
        """ArduPilot's DataFlash logs (``logs/*.BIN``) written so far, oldest first."""
        return sorted((self.workdir / "logs").glob("*.BIN"))

    def start(self) -> None:
        if self.workdir.exists() and any(self.workdir.iterdir()):
            raise SitlError(f"{self.workdir}: the SITL working folder must be new (an old "
                            "eeprom.bin would bring back the last run's parameters)")
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.instance, self._lock_fd = claim_instance()
        argv = [
            str(self.build.binary), "--model", "JSON:127.0.0.1", "--speedup", f"{self.speedup:g}",
            "--defaults", ",".join(str(p) for p in self.params), f"-I{self.instance}",
        ]
        with open(self.log_path, "w", encoding="utf-8") as log:
            log.write(" ".join(argv) + "\n")
            log.flush()
            try:
                self.popen = subprocess.Popen(
                    argv, cwd=self.workdir, stdout=log, stderr=subprocess.STDOUT,
                    stdin=subprocess.DEVNULL, start_new_session=True,
                )
            except OSError as exc:
                self.stop()
                raise SitlError(f"cannot start {argv[0]}: {exc}") from None

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def tail(self, n: int = 12) -> str:
        try:
            lines = self.log_path.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(f"  arducopter> {line}" for line in lines[-n:])

    def stop(self) -> int | None:
        """SIGKILL by PID (safe: SITL has nothing to flush but its log file), reap, release the
        instance. Returns the exit status (None if it never started)."""
        rc = None
        if self.popen is not None:
            if self.popen.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.popen.pid, signal.SIGKILL)
            rc = self.popen.wait(10.0)
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None
        return rc

    def __enter__(self) -> ArduPilotSitl:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
