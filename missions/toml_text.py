"""Reading a user's TOML file (a mission or a campaign): one set of clear errors for both.

Each function takes the error class of its caller (``MissionError``, ``CampaignError``), so
the message names the file and what was wrong with it: a directory, not UTF-8 (byte offset
and line), not TOML, a key given twice (with its table; ``tomllib`` names only the line).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any


def resolve_toml_path(
    name_or_path: str | Path, shipped: Mapping[str, Path], kind: str, error: type[Exception]
) -> Path:
    """An existing file, or the shipped one of that name (``_`` and ``-`` alike, ``.toml``
    optional); ``kind`` ("mission", "campaign") words the error."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        raise error(f"{path}: is a directory, not a {kind} file (give a .toml file)")
    key = str(name_or_path).removesuffix(".toml").replace("_", "-")
    if key in shipped:
        return shipped[key]
    raise error(
        f"{name_or_path}: no such file, and not a shipped {kind} (shipped: "
        f"{', '.join(shipped) or 'none'})"
    )


def read_utf8(path: Path, error: type[Exception]) -> str:
    """The file's text; unreadable or not UTF-8 is an ``error`` naming the byte and line."""
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not a file (give a .toml file)") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise error(
            f"{path}: not UTF-8 text: byte 0x{raw[exc.start]:02x} at byte offset {exc.start} "
            f"(line {line}): {exc.reason} (TOML files are UTF-8)"
        ) from None


def parse_toml(text: str, source: str, error: type[Exception]) -> dict[str, Any]:
    """``tomllib.loads``; invalid TOML is an ``error`` naming ``source`` (and, for a key
    given twice, the key and its table)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}{repeated_key(str(exc), text)}") from None


def repeated_key(message: str, text: str) -> str:
    """For tomllib's "Cannot overwrite a value (at line N, ...)": which key of which table
    is given twice ("" for any other message)."""
    match = re.match(r"Cannot overwrite a value \(at line (\d+),", message)
    lines = text.splitlines()
    if match is None or not 0 < int(match[1]) <= len(lines):
        return ""
    n = int(match[1])
    line = lines[n - 1].strip()
    key = line.split("=", 1)[0].strip() if "=" in line else line
    table = next((t.split("#")[0].strip() for t in reversed(lines[: n - 1])
                  if t.strip().startswith("[")), "the top level")
    return f": the key {key} of {table} is given twice (a key may appear once in a table)"
