"""A run's plots off its critical path, and ``quadhil plot DIR`` (draw them on demand).

Drawing the five figures of a 14 s flight costs more CPU than flying it, and importing
matplotlib alone about a second. So the runner starts the plot workers (``PlotWorkers``) when
the flight starts: they import matplotlib and the figure code while the flight flies, then wait
on their stdin. When ``telemetry.parquet`` is written the runner hands them the run folder
(``draw``), computes the metrics meanwhile, and collects the paths (``collect``) before it
returns, so the outputs are complete when ``quadhil run`` exits. The workers wait at nice 10, so
on a busy host their imports do not take CPU from the flight's processes. With two or more CPUs the
figures are split over two workers (each draws its share), else one worker draws them all.

    quadhil plot runs/ft1           # plots/*.png of a run folder, from its telemetry and mission
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import threading
from pathlib import Path

from missions.plot_names import FIGURE_NAMES
from missions.processes import die_with_parent

# the figures of missions.plots split into shares of about equal drawing time (measured)
SHARES = (
    ("attitude.png", "tracking_error.png", "roll_closeup.png"),
    ("adaptive_estimates.png", "rotors.png"),
)
COLLECT_TIMEOUT_S = 300.0


class PlotError(RuntimeError):
    """A plot worker failed; the message carries its error output."""


def plot_run(out_dir: str | os.PathLike, names: tuple[str, ...] | None = None) -> list[Path]:
    """Draw the figures ``names`` (None: all) of the run in ``out_dir`` into ``out_dir/plots``
    from its telemetry (``telemetry.parquet`` or ``.csv``) and ``mission.toml``."""
    from hil_bridge.ticklog import read_ticklog
    from missions.metrics import Telemetry
    from missions.mission_file import parse_mission
    from missions.plots import write_plots

    out = Path(out_dir)
    mission_path = out / "mission.toml"
    mission = parse_mission(mission_path.read_text(encoding="utf-8"), source=str(mission_path))
    tel = Telemetry.from_rows(*read_ticklog(out / "telemetry.parquet"))
    return write_plots(tel, mission, out / "plots", names)


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class PlotWorkers:
    """Worker processes started now (their imports overlap the flight), drawing later."""

    def __init__(
        self,
        python: str = sys.executable,
        workers: int | None = None,
        timeout_s: float = COLLECT_TIMEOUT_S,
    ):
        self._timeout_s = timeout_s
        self._threads: list[threading.Thread] = []
        n = workers or (2 if _cpus() >= 2 else 1)
        shares = SHARES if n >= 2 else (tuple(name for share in SHARES for name in share),)
        self._procs = [
            subprocess.Popen(
                [python, "-m", "missions.plot_process", "--worker", ",".join(share)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                preexec_fn=die_with_parent,  # a runner killed with SIGKILL leaves none
            )
            for share in shares
        ]
        self._results: list[tuple[str, str]] = [("", "")] * len(self._procs)

    def draw(self, out_dir: str | os.PathLike) -> None:
        """Hand the workers the run folder whose telemetry is written (each is then waited
        for in a thread of its own; ``collect`` joins them)."""
        line = f"{Path(out_dir).resolve()}\n"

        def wait(p: subprocess.Popen, k: int) -> None:
            try:
                self._results[k] = p.communicate(line, timeout=self._timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                self._results[k] = ("", f"did not finish within {self._timeout_s:g} s")

        self._threads = [
            threading.Thread(target=wait, args=(p, k), daemon=True)
            for k, p in enumerate(self._procs)
        ]
        for t in self._threads:
            t.start()

    def collect(self) -> list[Path]:
        """The paths the workers wrote, in ``missions.plots`` order; ``PlotError`` if one
        failed or did not finish within the timeout."""
        written: list[Path] = []
        for t, p, k in zip(self._threads, self._procs, range(len(self._procs))):
            t.join()
            out, err = self._results[k]
            if p.returncode != 0:
                raise PlotError(f"a plot worker failed (status {p.returncode}): {err.strip()}")
            written += [Path(line) for line in out.splitlines() if line]
        order = {name: i for i, name in enumerate(FIGURE_NAMES)}
        return sorted(written, key=lambda path: order.get(path.name, len(order)))

    def close(self) -> None:
        """Stop the workers that still run (a run that ended without outputs)."""
        for p in self._procs:
            if p.poll() is None:
                p.kill()
        for t in self._threads:
            t.join()
        for p in self._procs:
            p.wait()
            for stream in (p.stdin, p.stdout, p.stderr):
                if stream is not None and not stream.closed:
                    stream.close()

    def __enter__(self) -> PlotWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


WAITING_NICE = 10  # the worker's priority while the flight flies (back to normal to draw)


def _worker(names: tuple[str, ...]) -> int:
    # imported at low priority: on a busy host the flight's processes keep their CPU
    os.nice(WAITING_NICE)
    import missions.plots  # noqa: F401 (matplotlib, imported while the flight flies)
    from hil_bridge import tables  # noqa: F401

    line = sys.stdin.readline().strip()
    if not line:  # the run ended without telemetry: nothing to draw
        return 0
    with contextlib.suppress(PermissionError):  # only root may raise a priority again
        os.nice(-WAITING_NICE)
    for path in plot_run(line, names):
        print(path, flush=True)
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="a run folder (telemetry and mission.toml)")


def main(args: argparse.Namespace) -> int:
    from missions.mission_file import MissionError

    out = Path(args.dir)
    try:
        paths = plot_run(out)
    except (FileNotFoundError, MissionError) as exc:
        print(f"quadhil plot: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        sys.exit(_worker(tuple(sys.argv[2].split(","))))
    parser = argparse.ArgumentParser(prog="quadhil plot")
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))
