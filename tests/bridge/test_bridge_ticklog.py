"""Per-tick logs: exact values, the binary a killed run leaves, bad rows refused."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hil_bridge.ticklog import TickLog, read_ticklog

COLUMNS = ("t_us", "a", "b", "flag")


def test_rows_come_back_exactly_from_the_csv(tmp_path):
    # GIVEN rows of ints, awkward floats, a NaN and a bool, logged and closed
    rows = [
        (1000, 0.1, -1.0e-300, True),
        (2000, math.pi, math.nan, False),
        (2**53, 1.0 / 3.0, 123456789.125, 1),
    ]
    path = tmp_path / "log.csv"
    with TickLog(path, COLUMNS, flush_every=2) as log:
        for r in rows:
            log.append(r)
    # THEN the CSV holds every value exactly (integral ones without ".0") and no binary is left
    columns, data = read_ticklog(path)
    assert columns == list(COLUMNS)
    want = np.array(rows, dtype=float)
    assert np.array_equal(data, want, equal_nan=True)
    assert path.read_text().splitlines()[1] == "1000,0.1,-1e-300,1"
    assert not (tmp_path / "log.csv.bin").exists()


def test_a_killed_writer_leaves_the_rows_up_to_the_last_flush(tmp_path):
    # GIVEN a process that logs 25 rows with a flush every 10 and is then killed (SIGKILL)
    path = tmp_path / "k.csv"
    code = textwrap.dedent(f"""
        import os, signal
        from hil_bridge.ticklog import TickLog
        log = TickLog({str(path)!r}, ("t_us", "x"), flush_every=10)
        for k in range(25):
            log.append((k, k * 0.5))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run(
        [sys.executable, "-c", code],
        timeout=30,
        cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))),
    )
    assert proc.returncode == -9
    # THEN no CSV, but the binary reads back as the first 20 rows, exactly
    assert not path.exists()
    columns, data = read_ticklog(path)
    assert columns == ["t_us", "x"]
    assert np.array_equal(data, np.array([(k, k * 0.5) for k in range(20)]))


def test_a_row_of_the_wrong_length_is_refused_naming_the_counts(tmp_path):
    # GIVEN a log of 4 columns  WHEN a row of 3 values comes  THEN a clear error
    with (
        TickLog(tmp_path / "w.csv", COLUMNS) as log,
        pytest.raises(ValueError, match="row of 3 values for 4 columns"),
    ):
        log.append((1, 2.0, 3.0))


def test_a_value_that_is_not_a_number_is_refused(tmp_path):
    # GIVEN a log  WHEN a row holds None  THEN a TypeError, nothing is replaced by zero
    with (
        TickLog(tmp_path / "n.csv", COLUMNS) as log,
        pytest.raises(TypeError, match="not a number"),
    ):
        log.append((1, None, 3.0, 0))


def test_a_log_longer_than_a_formatting_block_comes_back_whole(tmp_path):
    # GIVEN 12,001 rows (more than two blocks of the CSV writer)
    rng = np.random.default_rng(6)
    rows = rng.standard_normal((12_001, 3))
    path = tmp_path / "long.csv"
    with TickLog(path, ("t_us", "x", "y"), flush_every=997) as log:
        for k, (x, y, _) in enumerate(rows):
            log.append((k, x, y))
    # WHEN read back  THEN every row, in order, exactly
    _, data = read_ticklog(path)
    assert data.shape == (12_001, 3)
    assert np.array_equal(data[:, 0], np.arange(12_001))
    assert np.array_equal(data[:, 1:], rows[:, :2])


def _former_csv(path, columns, data) -> None:
    """The CSV as this module wrote it before Arrow's writer: Python's ``repr`` of each value,
    integral values without ``.0`` (the text of the runs logged before)."""
    def fmt(v: float) -> str:
        s = float.__repr__(v)
        return s[:-2] if s.endswith(".0") else s

    lines = [",".join(columns)] + [",".join(map(fmt, row)) for row in data.tolist()]
    path.write_text("\n".join(lines) + "\n")


def test_the_former_csv_the_new_csv_and_parquet_hold_the_same_numbers(tmp_path):
    # GIVEN awkward values: tiny, huge, negative zero, NaN, inf, 1e10..1e16 (where Arrow's
    # text and repr's differ in spelling), random normals, integral times
    rng = np.random.default_rng(15)
    special = [0.0, -0.0, 1e-5, 2.5e-7, 12345678901.0, 1.5e16, 5e-324, math.nan, math.inf]
    data = np.column_stack([
        np.arange(len(special)) * 1000.0, special, rng.standard_normal(len(special)),
    ])
    columns = ("t_us", "x", "y")
    with (
        TickLog(tmp_path / "new.csv", columns) as a,
        TickLog(tmp_path / "new.parquet", columns) as b,
    ):
        for row in data:
            a.append(row)
            b.append(row)
    _former_csv(tmp_path / "old.csv", columns, data)
    # WHEN each form is read back  THEN the same columns and the same numbers, bit for bit
    for name in ("old.csv", "new.csv", "new.parquet"):
        got_columns, got = read_ticklog(tmp_path / name)
        assert got_columns == list(columns), name
        assert np.array_equal(got, data, equal_nan=True), name
        assert np.array_equal(np.signbit(got[:, 1]), np.signbit(data[:, 1])), name


def test_the_same_rows_give_byte_identical_files_of_either_form(tmp_path):
    # GIVEN the same 3,000 rows logged twice as CSV and twice as Parquet
    rows = np.random.default_rng(3).standard_normal((3000, 4))
    for k in (1, 2):
        for form in ("csv", "parquet"):
            with TickLog(tmp_path / f"{k}.{form}", COLUMNS) as log:
                for r in rows:
                    log.append(r)
    # THEN the two files of each form are identical byte for byte
    for form in ("csv", "parquet"):
        assert (tmp_path / f"1.{form}").read_bytes() == (tmp_path / f"2.{form}").read_bytes()


def test_a_log_is_read_in_whichever_form_it_was_written(tmp_path):
    # GIVEN a log written as Parquet  WHEN asked for by its CSV name  THEN its rows come back
    with TickLog(tmp_path / "p.parquet", ("t_us", "x")) as log:
        log.append((1, 0.5))
    assert read_ticklog(tmp_path / "p.csv")[1].tolist() == [[1.0, 0.5]]
    # AND a name with no log in any form is an error naming the forms looked for
    with pytest.raises(FileNotFoundError, match=r"q\.parquet"):
        read_ticklog(tmp_path / "q.csv")
