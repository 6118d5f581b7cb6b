"""Per-tick logs that cost under a microsecond a row in the 1 kHz loop and survive a killed run.

During the flight ``TickLog.append(row)`` packs the row's numbers into one little-endian
float64 record (one precompiled ``struct.Struct``: 0.7 µs for 60 values, a third of what
extending an ``array`` costs); every ``flush_every`` rows the records are appended to
``<path>.bin`` (a one-line JSON header with the column names, then the fixed-size records)
and flushed, so a run killed with SIGKILL leaves every row up to the last flush, in whole
records. ``close()`` turns it into the form ``path`` names and removes the binary file:

* ``*.parquet``: Apache Parquet (``hil_bridge.tables``), one float64 column per name, the
  values exactly; read directly by pyarrow, pandas, polars, DuckDB, MATLAB's ``parquetread``.
* anything else (``*.csv``): CSV, each value as the shortest text that reads back to the
  same float (integral values without ``.0``), written by Arrow's C++ CSV writer.

Two identical runs give byte-identical files of either form. Formatting a row of 30-60 floats
as text in Python costs 15-35 µs, more than the whole plant tick; that is why nothing is
formatted in the loop. ``read_ticklog(path)`` reads any form of a log: the file named, the
other form of the same log (``x.csv`` <-> ``x.parquet``), or the binary a killed run left.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from hil_bridge import tables

_MAGIC = "quadhil-ticklog-1"
_BLOCK_ROWS = tables.BLOCK_ROWS  # rows converted at a time: memory bounded by the block


class TickLog:
    """Append-only per-tick log with a fixed header.

    path : the file to produce (``.parquet``: Parquet; else CSV); ``<path>.bin`` meanwhile.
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
        """Flush, then write ``path`` (Parquet or CSV) and remove the binary file."""
        if self._closed:
            return
        self.flush()
        self._file.close()
        self._closed = True
        with open(self.bin_path, "rb") as src:
            columns = _bin_header(src, self.bin_path)
            tables.write_blocks(self.path, columns, _bin_blocks(src, len(columns)))
        self.bin_path.unlink()

    def __enter__(self) -> TickLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_csv(path: str | os.PathLike, columns: Sequence[str], data: np.ndarray) -> None:
    """Rows of ``data`` (N x len(columns)) as CSV, exact and deterministic."""
    tables.write_blocks(Path(path), columns, [np.asarray(data, dtype=float)], form="csv")


def write_log(path: str | os.PathLike, columns: Sequence[str], data: np.ndarray) -> None:
    """Rows of ``data`` in the form ``path`` names (``.parquet``: Parquet; else CSV)."""
    tables.write_blocks(Path(path), columns, [np.asarray(data, dtype=float)])


def _bin_header(f, path: Path) -> list[str]:
    header = json.loads(f.readline().decode("ascii"))
    if header.get("format") != _MAGIC:
        raise ValueError(f"{path}: not a quadhil tick log ({header.get('format')!r})")
    return header["columns"]


def _bin_blocks(src, n: int) -> Iterator[np.ndarray]:
    """The records after the header, ``_BLOCK_ROWS`` at a time; a partial last one left out."""
    record = 8 * n
    while True:
        raw = src.read(record * _BLOCK_ROWS)
        whole = len(raw) // record * record
        if whole:
            yield np.frombuffer(raw[:whole], dtype="<f8").reshape(-1, n)
        if len(raw) < record * _BLOCK_ROWS:
            return


def _read_bin(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, "rb") as f:
        columns = _bin_header(f, path)
        blocks = list(_bin_blocks(f, len(columns)))
    data = np.concatenate(blocks) if blocks else np.empty((0, len(columns)))
    return columns, data


def log_forms(path: str | os.PathLike) -> list[Path]:
    """Where a tick log named ``path`` may be, in the order read: the file, its other form
    (``.csv`` <-> ``.parquet``), then the binary of either that a killed run left."""
    path = Path(path)
    other = path.with_suffix(".csv" if path.suffix == ".parquet" else ".parquet")
    return [path, other, *(p.with_name(p.name + ".bin") for p in (path, other))]


def read_ticklog(path: str | os.PathLike) -> tuple[list[str], np.ndarray]:
    """(columns, N x len(columns) float array) of a tick log in any of ``log_forms(path)``:
    its CSV or Parquet file, or, when the run was killed before it could write one, the
    binary up to the last whole row."""
    forms = log_forms(path)
    for form in forms:
        if form.is_file():
            if form.suffix == ".bin":
                return _read_bin(form)
            return tables.read(form)
    raise FileNotFoundError(f"{path}: no tick log (nor {', '.join(p.name for p in forms[1:])})")
