"""A campaign's result table on disk: ``flights.csv``, one row per finished flight, appended and
fsynced as each flight lands, so an interrupted campaign (Ctrl-C, a killed worker, a lost
scheduler, a killed driver) keeps every finished flight and resumes from the file.

Why CSV and not Parquet: a Parquet file is readable only once its footer is written at close,
so a killed campaign would lose the file, or the table would be many small part files; an
appended CSV line is either whole or the torn last line, which ``open_store`` drops. The table
is small (5,000 flights x ~40 columns is ~2 MB), so a columnar format buys nothing here, and
every tool reads CSV (pandas, polars, a spreadsheet). Floats are written with ``repr`` (they
read back bit for bit), None as an empty cell; newlines in messages become " | ".

``campaign.json`` beside it holds the campaign's fingerprint: a folder of another campaign is
refused instead of mixed.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from missions.campaign_file import METRIC_NAMES, Campaign, CampaignError
from missions.campaign_params import PARAMETER_NAMES, parameter_spec

META_COLUMNS = ("flight", "sample", "law", "status", "message", "wall_s")
_INT_COLUMNS = {"flight", "sample"}
_STR_COLUMNS = {"law", "status", "message"}
RESULTS_FILE = "flights.csv"
CAMPAIGN_FILE = "campaign.json"

Row = dict[str, Any]


def parameter_columns(campaign: Campaign) -> tuple[str, ...]:
    """The parameters a flight's row carries: the varied ones and the seed."""
    return tuple(n for n in PARAMETER_NAMES if n in campaign.distributions or n == "seed")


def columns(campaign: Campaign) -> tuple[str, ...]:
    return META_COLUMNS + parameter_columns(campaign) + METRIC_NAMES


class ResultStore:
    """The rows on disk (``rows``: flight index -> row) and the appender of new ones."""

    def __init__(self, path: Path, header: Sequence[str], rows: dict[int, Row]):
        self.path = path
        self.header = tuple(header)
        self.rows = rows
        new = not path.exists() or path.stat().st_size == 0
        self._file = open(path, "a", encoding="utf-8", newline="")  # noqa: SIM115 (close())
        if new:
            self._write_line(self.header)

    def append(self, row: Mapping[str, Any]) -> bool:
        """Write one finished flight (flushed and fsynced); False if it is already there
        (a task Dask ran twice after a worker loss is kept once)."""
        k = int(row["flight"])
        if k in self.rows:
            return False
        self._write_line([_cell(row.get(c)) for c in self.header])
        self.rows[k] = dict(row)
        return True

    def _write_line(self, cells: Sequence[str]) -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(cells)
        self._file.write(buf.getvalue())
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def finalize(self) -> None:
        """Rewrite the table in flight order (atomically): a finished campaign's file is the
        same whatever order its flights landed in or how often it was resumed."""
        self.close()
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(self.header)
            for k in sorted(self.rows):
                w.writerow([_cell(self.rows[k].get(c)) for c in self.header])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)


def open_store(out: Path, campaign: Campaign) -> ResultStore:
    """The store of ``out`` for ``campaign``: created, or re-opened to resume (the rows already
    there are kept; a torn last line is dropped)."""
    out.mkdir(parents=True, exist_ok=True)
    ident = {"name": campaign.name, "fingerprint": campaign.fingerprint, "laws": campaign.laws}
    meta = out / CAMPAIGN_FILE
    if meta.exists():
        old = json.loads(meta.read_text(encoding="utf-8"))
        if old.get("fingerprint") != campaign.fingerprint:
            raise CampaignError(
                f"{out}: holds the results of another campaign ({old.get('name')!r}, fingerprint "
                f"{old.get('fingerprint')}; this one is {campaign.fingerprint}): "
                "use another --out, or remove the folder"
            )
    meta.write_text(json.dumps(ident, indent=2) + "\n", encoding="utf-8")
    path = out / RESULTS_FILE
    header = columns(campaign)
    rows = read_rows(path, header, repair=True) if path.exists() else {}
    return ResultStore(path, header, rows)


def read_rows(path: Path, header: Sequence[str] | None = None, repair: bool = False) -> dict:
    """flight index -> row of a ``flights.csv``; with ``repair`` a torn last line (a driver
    killed mid-write) is cut off the file."""
    text = path.read_text(encoding="utf-8")
    if repair and text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        with open(path, "r+", encoding="utf-8") as f:
            f.truncate(len(text.encode("utf-8")))
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return {}
    found = tuple(lines[0])
    if header is not None and found != tuple(header):
        raise CampaignError(f"{path}: its columns are not this campaign's; use another --out")
    rows: dict[int, Row] = {}
    for cells in lines[1:]:
        if len(cells) != len(found):
            raise CampaignError(f"{path}: a row with {len(cells)} cells, expected {len(found)}")
        row = {c: _parse(c, v) for c, v in zip(found, cells)}
        rows[row["flight"]] = row
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v).replace("\r", "").replace("\n", " | ")


def _parse(column: str, text: str) -> Any:
    if column in _STR_COLUMNS:
        return text
    if text == "":
        return None
    if column in _INT_COLUMNS or (column in PARAMETER_NAMES and parameter_spec(column).integer):
        return int(text)
    return float(text)
