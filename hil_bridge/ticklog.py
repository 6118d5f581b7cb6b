"""Per-tick logs that cost under a microsecond a row in the 1 kHz loop and survive a killed run.

During the flight ``TickLog.append(row)`` packs the row's numbers into one little-endian
float64 record (one precompiled ``struct.Struct``: 0.7 µs for 60 values, a third of what
extending an ``array`` costs); every ``flush_every`` rows the records are appended to
``<path>.bin`` (a one-line JSON header with the column names, then the fixed-size records)
and flushed, so a run killed with SIGKILL leaves every row up to the last flush, in whole
records. ``close()`` writes the CSV ``path`` from it (shortest exact ``repr`` of each value,
integral values without ``.0``) and removes the binary file: two identical runs give
byte-identical CSV files.

Formatting a row of 30-60 floats as text costs 15-35 µs in CPython, more than the whole plant
tick; that is why the text is written after the flight, not in the loop.
``read_ticklog(path)`` reads either form (the CSV, or the binary a killed run left).
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np

_MAGIC = "quadhil-ticklog-1"


class TickLog:
    """Append-only per-tick log with a fixed header.

    path : the CSV to produce; the flight writes ``<path>.bin`` meanwhile.
    columns : names of the columns (the first is usually ``t_us``).
    flush_every : rows buffered before a write (1000 ticks = 1 s at 1 kHz).
    Values must be numbers (bool, int, float, numpy scalars); ints are exact up to 2**53.
    """

    def __init__(self, path: str | os.PathLike, columns: Sequence[str], *, flush_every: int = 1000):
        if flush_every < 1:
            raise ValueError(f"flush_every must be >= 1, got {flush_every}")
        self.path = Path(path)
        self.bin_path = self.path.with_name(self.path.name + ".bin")
        self.columns = tuple(columns)
        self._n = len(self.columns)
        self._flush_every = flush_every
        self._pack = struct.Struct(f"<{self._n}d").pack
        self._records: list[bytes] = []
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.bin_path, "wb")  # noqa: SIM115 (closed by close())
        header = json.dumps({"format": _MAGIC, "columns": list(self.columns)})
        self._file.write(header.encode("ascii") + b"\n")
        self._file.flush()
        self.rows_written = 0
        self._closed = False

    def append(self, row: Sequence[float]) -> None:
        """Add one row (as many numbers as there are columns)."""
        records = self._records
        try:
            records.append(self._pack(*row))
        except struct.error as exc:
            if len(row) != self._n:
                raise ValueError(
                    f"{self.path}: row of {len(row)} values for {self._n} columns "
                    f"({', '.join(self.columns[:3])}, ...)"
                ) from None
            raise TypeError(f"{self.path}: a row value is not a number ({exc})") from None
        if len(records) >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        if self._closed or not self._records:
            return
        records = self._records
        self._file.write(b"".join(records))
        self._file.flush()
        self.rows_written += len(records)
        records.clear()

    def close(self) -> None:
        """Flush, then write the CSV and remove the binary file."""
        if self._closed:
            return
        self.flush()
        self._file.close()
        self._closed = True
        _csv_from_bin(self.bin_path, self.path)
        self.bin_path.unlink()

    def __enter__(self) -> TickLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _fmt(v: float) -> str:
    s = float.__repr__(v)
    return s[:-2] if s.endswith(".0") else s


_BLOCK_ROWS = 5000  # rows formatted at a time: a long log never becomes all Python objects


def _write_rows(f, data: np.ndarray) -> None:
    for start in range(0, len(data), _BLOCK_ROWS):
        rows = data[start : start + _BLOCK_ROWS].tolist()
        f.write("\n".join([",".join(map(_fmt, row)) for row in rows]) + "\n")


def write_csv(path: str | os.PathLike, columns: Sequence[str], data: np.ndarray) -> None:
    """Rows of ``data`` (N x len(columns)) as CSV, exact and deterministic."""
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(",".join(columns) + "\n")
        _write_rows(f, data)


def _bin_header(f, path: Path) -> list[str]:
    header = json.loads(f.readline().decode("ascii"))
    if header.get("format") != _MAGIC:
        raise ValueError(f"{path}: not a quadhil tick log ({header.get('format')!r})")
    return header["columns"]


def _csv_from_bin(bin_path: Path, csv_path: Path) -> None:
    """The CSV of a binary log, read and written block by block (memory bounded by the
    block, whatever the flight's length); a partial last record is left out."""
    with open(bin_path, "rb") as src, open(csv_path, "w", encoding="ascii", newline="\n") as f:
        columns = _bin_header(src, bin_path)
        f.write(",".join(columns) + "\n")
        record = 8 * len(columns)
        while True:
            raw = src.read(record * _BLOCK_ROWS)
            whole = len(raw) // record * record
            if whole:
                _write_rows(f, np.frombuffer(raw[:whole], dtype="<f8").reshape(-1, len(columns)))
            if len(raw) < record * _BLOCK_ROWS:
                break


def _read_bin(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, "rb") as f:
        columns = _bin_header(f, path)
        raw = f.read()
    n = len(columns)
    whole = len(raw) // (8 * n) * (8 * n)  # a killed writer may leave a partial record
    data = np.frombuffer(raw[:whole], dtype="<f8").reshape(-1, n)
    return columns, data


def read_ticklog(path: str | os.PathLike) -> tuple[list[str], np.ndarray]:
    """(columns, N x len(columns) float array) of a tick log: its CSV, or, when the run was
    killed before it could write one, the binary ``<path>.bin`` up to the last whole row."""
    path = Path(path)
    if path.is_file():
        with open(path, encoding="ascii") as f:
            columns = f.readline().strip().split(",")
            rows = [line.split(",") for line in f.read().splitlines()]
        rows = [r for r in rows if len(r) == len(columns)]
        return columns, np.array(rows, dtype=float).reshape(-1, len(columns))
    binary = path.with_name(path.name + ".bin")
    if binary.is_file():
        return _read_bin(binary)
    raise FileNotFoundError(f"{path}: no tick log (nor {binary.name})")
