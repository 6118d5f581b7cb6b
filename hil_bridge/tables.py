"""Float tables (N rows x named float64 columns) as Parquet or CSV files, through pyarrow.

Parquet is the primary form of the per-tick records: columnar, every value exactly, typed,
compressed (zstd), and read directly by pyarrow, pandas, polars, DuckDB or MATLAB. CSV is the
text form people open in a spreadsheet: Arrow's C++ writer puts each value as the shortest text
that reads back to the same float (``0.1``, ``1e-300``, ``-0``, integral values without a
``.0``), 5-10x faster than formatting the floats in Python. Both are written block by block
(memory bounded, whatever a flight's length) and deterministically: the same numbers give the
same bytes (Parquet's footer names the pyarrow version, nothing else varies).
pyarrow is imported on first use, so the flight processes do not pay for it before they close.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

BLOCK_ROWS = 50_000  # rows per Parquet row group / per CSV batch
PARQUET_COMPRESSION = "zstd"


def _schema(pa, columns: Sequence[str]):
    return pa.schema([pa.field(name, pa.float64()) for name in columns])


def _batch(pa, schema, block: np.ndarray):
    block = np.ascontiguousarray(np.asarray(block, dtype=float).T)
    return pa.RecordBatch.from_arrays([pa.array(col) for col in block], schema=schema)


def write_blocks(
    path: Path, columns: Sequence[str], blocks: Iterable[np.ndarray], form: str | None = None
) -> None:
    """Write the blocks (each k x len(columns)) as one table to ``path``: Parquet when
    ``form`` is "parquet" (None: when the name ends in ``.parquet``), else CSV."""
    import pyarrow as pa

    form = form or ("parquet" if path.suffix == ".parquet" else "csv")
    schema = _schema(pa, columns)
    if form == "parquet":
        import pyarrow.parquet as pq

        with pq.ParquetWriter(
            path, schema, compression=PARQUET_COMPRESSION, use_dictionary=False
        ) as w:
            wrote = False
            for block in blocks:
                w.write_batch(_batch(pa, schema, block), row_group_size=BLOCK_ROWS)
                wrote = True
            if not wrote:
                w.write_table(schema.empty_table())
        return
    import pyarrow.csv as pacsv

    with open(path, "wb") as f:
        f.write((",".join(columns) + "\n").encode("ascii"))
        with pacsv.CSVWriter(
            f, schema, write_options=pacsv.WriteOptions(include_header=False)
        ) as w:
            for block in blocks:
                for start in range(0, len(block), BLOCK_ROWS):
                    w.write_batch(_batch(pa, schema, block[start : start + BLOCK_ROWS]))


def read(path: Path) -> tuple[list[str], np.ndarray]:
    """(columns, N x len(columns) floats) of a Parquet or CSV table written by
    ``write_blocks`` (or by hand: a CSV of numbers, ``nan`` allowed, with a header line)."""
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        # ParquetFile, not read_table: the same table without importing pyarrow.dataset
        # (0.1-0.2 s of every run's critical path)
        with pq.ParquetFile(path) as f:
            table = f.read()
        columns = list(table.column_names)
    else:
        with open(path, encoding="ascii") as f:
            columns = f.readline().strip().split(",")
        table = _read_csv(path, columns)
        if table is None:  # a row cut short (a killed writer): the rows that are whole
            return columns, _read_csv_slowly(path, columns)
    data = np.empty((table.num_rows, len(columns)))
    for i, col in enumerate(table.columns):
        data[:, i] = col.to_numpy(zero_copy_only=False)
    return columns, data


def _read_csv(path: Path, columns: list[str]):
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [f"c{i}" for i in range(len(columns))]  # header names may repeat
    try:
        return pacsv.read_csv(
            path,
            read_options=pacsv.ReadOptions(column_names=names, skip_rows=1),
            convert_options=pacsv.ConvertOptions(column_types=dict.fromkeys(names, pa.float64())),
        )
    except pa.ArrowInvalid:
        return None


def _read_csv_slowly(path: Path, columns: list[str]) -> np.ndarray:
    with open(path, encoding="ascii") as f:
        rows = [line.split(",") for line in f.read().splitlines()[1:]]
    rows = [r for r in rows if len(r) == len(columns)]
    return np.array(rows, dtype=float).reshape(-1, len(columns))
