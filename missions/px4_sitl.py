"""A real PX4 SITL process (``px4_sitl_default``): find the build, claim a free instance,
start it in a fresh working folder, stop it by PID, find its ULog.

    build = Px4Build.at(os.environ["PX4_SITL_BUILD"])  # bin/px4 and etc/ checked
    with Px4Sitl(build, workdir) as px4:      # instance N claimed, PX4 started
        px4.sim_port, px4.api_port            # TCP 4560+N (our plant listens), UDP 14540+N
        ...                                   # (MAVSDK listens: udpin://127.0.0.1:14540+N)
    px4.ulog_path()                           # the run's ULog (kept in workdir/log/)

PX4 is the TCP client of the simulator: start the plant's server first. Instance numbers
0..9 (PX4 gives instance N its own API port 14540+N only up to 9) are claimed with an
exclusive ``flock`` on ``/tmp/quadhil-px4-N.lock`` held for the process's life, and only
when PX4's own lock (``/tmp/px4_lock-N``, also an flock) is free and the instance's ports
are free, so parallel test runs and a PX4 someone else started never collide. Stopping:
SIGKILL to PX4's PID (and its process group, which it leads) after ``grace_s`` (SIGTERM does
not stop it while it waits for the simulator), then its lock and socket files are removed.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

ENV_BUILD = "PX4_SITL_BUILD"
AIRFRAME_NONE_IRIS = 10016
MAX_INSTANCE = 9


class Px4Error(RuntimeError):
    """PX4 could not be found, started or stopped; the message says why."""


@dataclass(frozen=True)
class Px4Build:
    """A PX4 SITL build folder: ``bin/px4`` and ``etc/`` (the ROMFS)."""

    root: Path

    @property
    def px4(self) -> Path:
        return self.root / "bin" / "px4"

    @property
    def etc(self) -> Path:
        return self.root / "etc"

    @classmethod
    def at(cls, path: str | os.PathLike) -> Px4Build:
        """The build at ``path``; raises ``Px4Error`` naming what is missing."""
        root = Path(path).expanduser().resolve()
        build = cls(root)
        if not os.access(build.px4, os.X_OK):
            raise Px4Error(f"PX4 build {root}: no executable bin/px4")
        if not (build.etc / "init.d-posix" / "rcS").is_file():
            raise Px4Error(f"PX4 build {root}: no etc/init.d-posix/rcS")
        return build


def px4_skip_reason() -> str | None:
    """None when ``PX4_SITL_BUILD`` names a usable build, else the one-line reason."""
    path = os.environ.get(ENV_BUILD)
    if not path:
        return f"{ENV_BUILD} is not set (a folder with bin/px4 and etc/; .ci/run sets it)"
    try:
        Px4Build.at(path)
    except Px4Error as exc:
        return f"{ENV_BUILD}: {exc}"
    return None


def instance_ports(n: int) -> dict[str, tuple[int, int]]:
    """PX4 instance ``n``'s ports as (socket type, port): simulator TCP 4560+n, API remote
    14540+n (where MAVSDK listens), API local 14580+n, GCS local 18570+n."""
    return {
        "sim": (socket.SOCK_STREAM, 4560 + n),
        "api": (socket.SOCK_DGRAM, 14540 + n),
        "api_local": (socket.SOCK_DGRAM, 14580 + n),
        "gcs_local": (socket.SOCK_DGRAM, 18570 + n),
    }


def _port_free(kind: int, port: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def _flock_free(path: Path) -> bool:
    """True when nobody holds an flock on ``path`` (a missing file is free)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return True
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    finally:
        os.close(fd)
    return True


def px4_lock_files(n: int) -> tuple[Path, Path]:
    """PX4's own per-instance files: ``/tmp/px4_lock-N``, ``/tmp/px4-sock-N``."""
    return Path(f"/tmp/px4_lock-{n}"), Path(f"/tmp/px4-sock-{n}")


def claim_instance(first: int = 0) -> tuple[int, IO]:
    """(instance number, the open claim file holding its flock): the lowest instance from
    ``first`` that nobody uses. Raises ``Px4Error`` when all ten are taken."""
    for n in range(first, MAX_INSTANCE + 1):
        claim = open(f"/tmp/quadhil-px4-{n}.lock", "a")  # noqa: SIM115 (held while PX4 runs)
        try:
            fcntl.flock(claim, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            claim.close()
            continue
        if _flock_free(px4_lock_files(n)[0]) and all(
            _port_free(kind, port) for kind, port in instance_ports(n).values()
        ):
            return n, claim
        claim.close()
    raise Px4Error(f"no free PX4 instance in 0..{MAX_INSTANCE} (locks or ports in use)")


class Px4Sitl:
    """One PX4 SITL process on a claimed instance, in ``workdir`` (created; gets a copy of
    the build's ``etc/``; PX4's console output goes to ``workdir/px4.log``).

    airframe : ``SYS_AUTOSTART`` (10016 none_iris: quad-X, PX4's default multicopter gains,
        no simulator-side model).
    params : extra ``PX4_PARAM_<name>`` start-up overrides (none by default).
    instance : a fixed instance number (None: claim the first free one).
    grace_s : how long ``stop`` lets PX4 exit by itself before SIGKILL.
    """

    def __init__(
        self,
        build: Px4Build,
        workdir: str | os.PathLike,
        *,
        airframe: int = AIRFRAME_NONE_IRIS,
        params: dict[str, float | int] | None = None,
        instance: int | None = None,
        grace_s: float = 0.5,
    ):
        self.build = build
        self.workdir = Path(workdir)
        self.airframe = airframe
        self.params = dict(params or {})
        self.grace_s = grace_s
        self._instance = instance
        self._claim: IO | None = None
        self.instance: int | None = None
        self.popen: subprocess.Popen | None = None
        self._log: IO | None = None
        self.started_at: float | None = None

    @property
    def sim_port(self) -> int:
        return 4560 + self._n()

    @property
    def api_port(self) -> int:
        """The UDP port PX4's API link sends to (MAVSDK: ``udpin://127.0.0.1:PORT``)."""
        return 14540 + self._n()

    @property
    def api_url(self) -> str:
        return f"udpin://127.0.0.1:{self.api_port}"

    @property
    def gcs_local_port(self) -> int:
        """PX4's own port of its GCS link (send MAVLink there to reach it)."""
        return 18570 + self._n()

    @property
    def system_id(self) -> int:
        return self._n() + 1  # rcS: MAV_SYS_ID = instance + 1

    def _n(self) -> int:
        if self.instance is None:
            raise Px4Error("PX4 has no instance yet: call claim() or start()")
        return self.instance

    def claim(self) -> int:
        """Claim the instance (before starting the plant on ``sim_port``)."""
        if self.instance is None:
            if self._instance is None:
                self.instance, self._claim = claim_instance()
            else:
                self.instance = self._instance
        return self.instance

    def start(self) -> None:
        """Start PX4 (claims an instance first if needed). The plant must be listening."""
        n = self.claim()
        self.workdir.mkdir(parents=True, exist_ok=True)
        etc = self.workdir / "etc"
        if not etc.exists():
            shutil.copytree(self.build.etc, etc, symlinks=True)
        bin_dir = self._command_links()
        env = dict(os.environ, PX4_SYS_AUTOSTART=str(self.airframe))
        env["PATH"] = f"{bin_dir}:{env.get('PATH', '')}"
        env.pop("PX4_SIM_MODEL", None)
        for name, value in self.params.items():
            env[f"PX4_PARAM_{name}"] = str(value)
        self._log = open(self.workdir / "px4.log", "w", encoding="utf-8")  # noqa: SIM115
        argv = [str(self.build.px4), "-d", "-i", str(n), "-s", "etc/init.d-posix/rcS",
                str(self.workdir)]
        self.popen = subprocess.Popen(
            argv, cwd=self.workdir, env=env, stdin=subprocess.DEVNULL, stdout=self._log,
            stderr=subprocess.STDOUT, start_new_session=True,
        )
        self.started_at = time.monotonic()

    def _command_links(self) -> Path:
        """``workdir/bin``: PX4's command links (``px4-param`` ...) as symlinks to the
        build's ``bin/px4``, ``px4-alias.sh`` copied. The rcS scripts call the commands
        through PATH; a build whose links were copied as plain files (text ``px4``, not
        executable) cannot run them from its own folder."""
        bin_dir = self.workdir / "bin"
        bin_dir.mkdir(exist_ok=True)
        for src in (self.build.root / "bin").iterdir():
            dst = bin_dir / src.name
            if dst.exists() or dst.is_symlink():
                continue
            if src.name == "px4-alias.sh":
                shutil.copyfile(src, dst)
            elif src.name.startswith("px4-") or src.name == "px4":
                dst.symlink_to(self.build.px4)
        return bin_dir

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def log_text(self) -> str:
        path = self.workdir / "px4.log"
        return path.read_text(encoding="utf-8", errors="replace") if path.exists() else ""

    def stop(self) -> int | None:
        """Stop PX4 by its PID: ``grace_s`` to exit, then SIGKILL (PID and its process
        group); remove its lock and socket files; release the instance. Returns its exit
        status (None if it never started)."""
        rc = None
        p = self.popen
        if p is not None:
            try:
                rc = p.wait(self.grace_s)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(p.pid, signal.SIGKILL)
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(p.pid, signal.SIGKILL)
                rc = p.wait(10.0)
        if self._log is not None:
            self._log.close()
            self._log = None
        if self.instance is not None and p is not None:
            for path in px4_lock_files(self.instance):
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
        if self._claim is not None:
            self._claim.close()
            self._claim = None
        return rc

    def ulog_path(self) -> Path:
        """The newest ULog PX4 wrote in ``workdir/log/``; ``Px4Error`` when there is none."""
        logs = sorted((self.workdir / "log").glob("*/*.ulg"), key=lambda p: p.stat().st_mtime)
        if not logs:
            raise Px4Error(f"PX4 wrote no ULog under {self.workdir / 'log'}")
        return logs[-1]

    def __enter__(self) -> Px4Sitl:
        self.claim()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
