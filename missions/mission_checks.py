"""The checks of mission files' values: errors that name file, table, key, value and the rule
(``MissionError``). Reading and writing the TOML text: ``missions.toml_text``.

    ctx = Ctx(source, "mission")
    ctx.number(table, "duration_s", lo=0.0, hi=2147.0, lo_open=True)   # default None: required
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any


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
