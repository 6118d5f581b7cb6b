"""Telemetry log (``.tlog``) of every frame of a link, both directions, that survives SIGKILL.

Format (QGroundControl / MAVProxy / pymavlink ``mavlogfile``): for each frame an 8-byte
big-endian timestamp in µs since the Unix epoch (wall clock, or the log's start plus the
simulation time: ``clock``), then the raw MAVLink frame. pymavlink's
``mavutil.mavlink_connection(path)`` and ``mavlogdump.py`` read it.

Writes are buffered in memory and go to the file, with one ``write`` of whole records, every
``flush_frames`` frames or ``flush_interval_s`` seconds, whichever comes first; the file is
unbuffered below that, so a process killed at any moment leaves a file that ends on a record
boundary, readable up to the last flushed frame (at most ``flush_frames`` frames or
``flush_interval_s`` are lost).
"""

from __future__ import annotations

import contextlib
import os
import struct
import time
from pathlib import Path

_TS = struct.Struct(">Q")
_time_ns = time.time_ns
_monotonic_ns = time.monotonic_ns


CLOCKS = ("wall", "sim")


class TlogWriter:
    """Append frames with their receive/send time.

    path : file to create (parent folders are made); an existing file is replaced.
    flush_frames : frames buffered before a write (64 = 64 ms at 1 kHz).
    flush_interval_s : longest time a frame stays in the buffer (checked on each frame).
    clock : "wall": the wall clock when the frame passes; "sim": the log's start time plus
        the simulation time ``sim_time_us`` the owner keeps up to date (the tick's
        ``time_usec``), so pymavlink's tools (mavsummarize, MAVExplorer) show a lockstep
        flight's real duration however fast it ran.
    """

    def __init__(
        self, path: str | os.PathLike, *, flush_frames: int = 64, flush_interval_s: float = 0.1,
        clock: str = "wall",
    ):
        if clock not in CLOCKS:
            raise ValueError(f"tlog clock {clock!r}: one of {', '.join(CLOCKS)}")
        self._sim = clock == "sim"
        self.t0_unix_us = _time_ns() // 1000
        self.sim_time_us = 0
        if flush_frames < 1:
            raise ValueError(f"flush_frames must be >= 1, got {flush_frames}")
        if not flush_interval_s > 0:
            raise ValueError(f"flush_interval_s must be > 0, got {flush_interval_s}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._parts: list[bytes] = []
        self._flush_frames = flush_frames
        self._interval_ns = int(flush_interval_s * 1e9)
        self._last_flush_ns = time.monotonic_ns()

    def write(self, frame: bytes, t_unix_us: int | None = None) -> None:
        """Log one frame (time of send or receipt, µs since the Unix epoch; now by default)."""
        parts = self._parts
        if t_unix_us is None:
            t_unix_us = self.t0_unix_us + self.sim_time_us if self._sim else _time_ns() // 1000
        parts.append(_TS.pack(t_unix_us))
        parts.append(frame)
        if len(parts) >= 2 * self._flush_frames or (
            _monotonic_ns() - self._last_flush_ns >= self._interval_ns
        ):
            self.flush()

    def flush_if_due(self) -> None:
        """Flush when the oldest buffered frame has waited ``flush_interval_s`` (call it when
        the link is idle, so a quiet link does not keep its last frames in memory)."""
        if self._parts and time.monotonic_ns() - self._last_flush_ns >= self._interval_ns:
            self.flush()

    def flush(self) -> None:
        if self._fd < 0:
            return
        self._last_flush_ns = time.monotonic_ns()
        if not self._parts:
            return
        view = memoryview(b"".join(self._parts))
        self._parts.clear()
        while view:
            written = os.write(self._fd, view)
            view = view[written:]

    def close(self) -> None:
        if self._fd < 0:
            return
        self.flush()
        os.close(self._fd)
        self._fd = -1

    @property
    def closed(self) -> bool:
        return self._fd < 0

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # best effort: a dropped writer still leaves its frames
        with contextlib.suppress(Exception):
            self.close()
