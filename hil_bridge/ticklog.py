"""Per-tick CSV logs that cost almost nothing in the 1 kHz loop and survive a killed run.

``TickLog.append(row)`` stores a tuple; every ``flush_every`` rows (and on ``close``) the
buffer is formatted and written with ``repr`` of each value, which is exact and
deterministic, so two identical runs give byte-identical files. A run killed with SIGKILL
loses at most the last ``flush_every`` rows; every written line is complete (the file is
written in whole-line chunks and flushed).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path


class TickLog:
    """Append-only CSV log with a fixed header.

    columns : names of the columns, the first is usually ``t_us``.
    path : file to write; parent folders are created.
    flush_every : rows buffered before a write (1000 ticks = 1 s at 1 kHz).
    """

    def __init__(self, path: str | os.PathLike, columns: Sequence[str], *, flush_every: int = 1000):
        if flush_every < 1:
            raise ValueError(f"flush_every must be >= 1, got {flush_every}")
        self.path = Path(path)
        self.columns = tuple(columns)
        self._n = len(self.columns)
        self._rows: list[tuple] = []
        self._flush_every = flush_every
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", encoding="ascii", newline="\n")  # noqa: SIM115
        self._file.write(",".join(self.columns) + "\n")
        self._file.flush()
        self.rows_written = 0

    def append(self, row: tuple) -> None:
        """Add one row (a tuple of numbers, as many as there are columns)."""
        self._rows.append(row)
        if len(self._rows) >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        if not self._rows or self._file.closed:
            return
        n = self._n
        lines = []
        for row in self._rows:
            if len(row) != n:
                raise ValueError(
                    f"{self.path}: row of {len(row)} values for {n} columns ({self.columns[:3]}...)"
                )
            lines.append(",".join(map(_fmt, row)))
        self._file.write("\n".join(lines) + "\n")
        self._file.flush()
        self.rows_written += len(self._rows)
        self._rows.clear()

    def close(self) -> None:
        if self._file.closed:
            return
        self.flush()
        self._file.close()

    def __enter__(self) -> TickLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _fmt(value: object) -> str:
    # float.__repr__ also for numpy.float64 (a float subclass whose repr reads "np.float64(..)")
    if isinstance(value, float):
        return float.__repr__(value)
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return int.__repr__(value)
    if hasattr(value, "__index__"):  # numpy integers
        return str(int(value))
    if isinstance(value, str):
        return value
    raise TypeError(f"tick log value {value!r} of type {type(value).__name__} is not a number")
