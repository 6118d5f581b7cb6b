"""The TOML values of mission and campaign files: checks whose errors name file, table, key,
value and the rule (``MissionError``), and TOML text written back.

    ctx = Ctx(source, "mission")
    ctx.number(table, "duration_s", lo=0.0, hi=2147.0, lo_open=True)   # default None: required
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

TOP_KEYS = ("mission", "vehicle", "sensors", "design", "controller", "event")


class MissionError(ValueError):
    """A mission file that cannot be flown; the message names file, key, value and the rule."""


# -- checks -------------------------------------------------------------------------------
def table(doc: Mapping[str, Any], name: str, source: str) -> Mapping[str, Any]:
    """``doc[name]`` (``{}`` when absent), which must be a table."""
    t = doc.get(name, {})
    if not isinstance(t, dict):
        raise MissionError(f"{source}: {name} must be a table ([{name}]), got {t!r}")
    return t


def no_unknown(
    t: Mapping[str, Any], allowed: Sequence[str], source: str, where: str, what: str = "key"
) -> None:
    """Refuse the first key of ``t`` not in ``allowed``, naming the ones allowed."""
    for key in t:
        if key not in allowed:
            raise MissionError(
                f"{source}: {where} {key} = {short(t[key])}: unknown {what}; allowed: "
                f"{', '.join(allowed)}"
            )


def short(v: Any) -> str:
    s = repr(v)
    return s if len(s) < 60 else s[:57] + "..."


@dataclass(frozen=True)
class Ctx:
    """Checks of the values of one table (``where``) of one file (``source``); a ``default``
    of None makes a key required."""

    source: str
    where: str

    def _err(self, key: str, value: Any, rule: str) -> MissionError:
        return MissionError(f"{self.source}: [{self.where}] {key} = {short(value)}: {rule}")

    def _get(self, t: Mapping[str, Any], key: str, default: Any) -> Any:
        if key in t:
            return t[key]
        if default is None:
            raise MissionError(f"{self.source}: [{self.where}] missing required key {key}")
        return default

    def number(self, t, key, *, default=None, lo=-math.inf, hi=math.inf, lo_open=False) -> float:
        v = self._get(t, key, default)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self._err(key, v, "must be a number")
        v = float(v)
        if math.isnan(v) or math.isinf(v):
            raise self._err(key, v, "must be finite")
        if (v <= lo if lo_open else v < lo) or v > hi:
            lo_s = f"({lo:g}" if lo_open else f"[{lo:g}"
            raise self._err(key, v, f"allowed range {lo_s}, {hi:g}]")
        return v

    def integer(self, t, key, *, default=None, lo=-(2**63), hi=2**63) -> int:
        v = self._get(t, key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._err(key, v, "must be a whole number")
        if not lo <= v <= hi:
            raise self._err(key, v, f"allowed range [{lo}, {hi}]")
        return v

    def string(self, t, key, *, default=None) -> str:
        v = self._get(t, key, default)
        if not isinstance(v, str):
            raise self._err(key, v, "must be a string")
        return v

    def choice(self, t, key, allowed: Sequence[str], *, default=None) -> str:
        v = self._get(t, key, default)
        if v not in allowed:
            raise self._err(key, v, f"allowed: {', '.join(map(repr, allowed))}")
        return v

    def boolean(self, t, key, *, default=None) -> bool:
        v = self._get(t, key, default)
        if not isinstance(v, bool):
            raise self._err(key, v, "must be true or false")
        return v

    def vector(self, t, key, *, default=None, lo=-math.inf, hi=math.inf):
        v = self._get(t, key, default)
        if (
            not isinstance(v, list | tuple)
            or len(v) != 3
            or any(isinstance(x, bool) or not isinstance(x, int | float) for x in v)
        ):
            raise self._err(key, v, "must be a list of 3 numbers [x, y, z] (body FRD)")
        out = tuple(float(x) for x in v)
        if any(math.isnan(x) or math.isinf(x) or not lo <= x <= hi for x in out):
            raise self._err(key, v, f"each component must be finite and in [{lo:g}, {hi:g}]")
        return out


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
