"""Reading a user's TOML file (a mission or a campaign): one set of clear errors for both; and
writing mission tables back as TOML text.

Each function takes the error class of its caller (``MissionError``, ``CampaignError``), so
the message names the file and what was wrong with it: a directory, not UTF-8 (byte offset
and line), not TOML, a key given twice (with its table; ``tomllib`` names only the line).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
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


TOP_KEYS = ("mission", "vehicle", "sensors", "design", "controller", "event")


# -- writing ------------------------------------------------------------------------------
def tables_to_toml(doc: Mapping[str, Any], header: str = "") -> str:
    """TOML text of mission tables (``[mission]`` ... and ``[[event]]``) that parses back to
    the very same tables (``mission_from_tables`` of either flies the same flight; unlike
    ``Mission.to_toml``, no default is written, so none is rounded through float32)."""
    lines = [f"# {line}" for line in header.splitlines()]
    for name in TOP_KEYS:
        if name not in doc:
            continue
        rows = doc[name] if name == "event" else [doc[name]]
        for table in rows:
            lines += ["", f"[[{name}]]" if name == "event" else f"[{name}]"]
            lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v) or math.isnan(v):
            raise ValueError(f"cannot write {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")


def dataclass_lines(obj: Any) -> list[str]:
    if not is_dataclass(obj):
        raise TypeError(f"{obj!r} is not a dataclass")
    lines = []
    for f in fields(obj):
        if f.name.startswith("_"):
            continue
        value = getattr(obj, f.name)
        if is_dataclass(value) or isinstance(value, dict):
            continue  # nested tables are derived (e.g. geometry); the scalars define them
        try:
            lines.append(f"{f.name} = {toml_value(value)}")
        except TypeError:
            continue
    return lines
