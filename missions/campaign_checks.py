"""The checks of campaign files' values (``missions.campaign_file``), the parameters' sampling
distributions included: errors that name the
file, table, key, value and the rule (``CampaignError``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from missions.campaign_params import DISTRIBUTIONS, PARAMETER_NAMES, Distribution, parameter_spec


class CampaignError(ValueError):
    """A campaign file that cannot be flown; the message names file, key, value and the rule."""


@dataclass(frozen=True)
class Errors:
    source: str

    def at(self, where: str, key: str, value: Any, rule: str) -> CampaignError:
        text = repr(value) if not isinstance(value, dict) else inline(value)
        text = text if len(text) < 90 else text[:87] + "..."
        return CampaignError(f"{self.source}: {where} {key} = {text}: {rule}")


def inline(t: Mapping[str, Any]) -> str:
    return "{" + ", ".join(f"{k} = {json.dumps(v)}" for k, v in t.items()) + "}"


def is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def get_table(doc: Mapping[str, Any], name: str, err: Errors, required: bool = False) -> dict:
    if name not in doc:
        if required:
            raise CampaignError(f"{err.source}: missing the [{name}] table")
        return {}
    t = doc[name]
    if not isinstance(t, dict):
        raise err.at("top level", name, t, f"must be a table ([{name}])")
    return t


def get_string(t: Mapping[str, Any], key: str, err: Errors, default: str | None = None) -> str:
    v = t.get(key, default)
    if not isinstance(v, str):
        raise err.at("[campaign]", key, v, "must be a string")
    return v


def get_number(t, key, err: Errors, where: str = "[campaign]", default: float | None = None):
    if key not in t:
        if default is None:
            raise CampaignError(f"{err.source}: {where} missing required key {key}")
        return default
    v = t[key]
    if not is_number(v) or not math.isfinite(v):  # ±inf defaults never come from a file
        raise err.at(where, key, v, "must be a finite number")
    return float(v)


def get_integer(t, key, err: Errors, lo: int, hi: int, default: int | None = None) -> int:
    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise err.at("[campaign]", key, v, f"must be a whole number in [{lo}, {hi}]")
    return v


_DIST_KEYS = {
    "uniform": ("dist", "min", "max"),
    "normal": ("dist", "mean", "std", "min", "max"),
    "log-uniform": ("dist", "min", "max"),
    "choice": ("dist", "values"),
}


def distribution(key: str, raw: Any, err: Errors) -> Distribution:
    """The sampling distribution of ``[parameters] key`` (a number: that value)."""
    where = "[parameters]"
    if key not in PARAMETER_NAMES:
        raise err.at(where, key, raw, f"unknown parameter; allowed: {', '.join(PARAMETER_NAMES)}")
    integer = parameter_spec(key).integer
    if is_number(raw):
        return Distribution("choice", values=(float(raw),))
    if not isinstance(raw, dict):
        raise err.at(where, key, raw, "must be a number or a table {dist = ..., ...}")
    kind = raw.get("dist")
    if kind not in DISTRIBUTIONS:
        raise err.at(where, key, raw, f"dist must be one of {', '.join(map(repr, DISTRIBUTIONS))}")
    for k in raw:
        if k not in _DIST_KEYS[kind]:
            raise err.at(
                where,
                key,
                raw,
                f"unknown key {k!r} for {kind}; allowed: {', '.join(_DIST_KEYS[kind])}",
            )
    if kind == "choice":
        values = raw.get("values")
        if not isinstance(values, list) or not values or not all(map(is_number, values)):
            raise err.at(where, key, raw, "choice needs values = [a non-empty list of numbers]")
        if integer and not all(isinstance(v, int) for v in values):
            raise err.at(where, key, raw, f"{key} takes whole numbers")
        return Distribution("choice", values=tuple(float(v) for v in values))
    at = f"{where} {key}"
    optional = kind == "normal"  # a normal's bounds are optional (then it is not truncated)
    lo = get_number(raw, "min", err, at, default=-math.inf if optional else None)
    hi = get_number(raw, "max", err, at, default=math.inf if optional else None)
    if lo > hi:
        raise err.at(where, key, raw, f"min = {lo!r} > max = {hi!r}; allowed: min <= max")
    if kind == "log-uniform" and lo <= 0.0:
        raise err.at(where, key, raw, f"log-uniform needs min > 0 (got {lo!r})")
    if kind == "normal":
        mean, std = get_number(raw, "mean", err, at), get_number(raw, "std", err, at)
        if not std > 0.0:
            raise err.at(where, key, raw, f"std = {std!r}; allowed: std > 0")
        if lo == hi:
            raise err.at(where, key, raw, "normal needs min < max")
        return Distribution("normal", lo, hi, mean=mean, std=std)
    return Distribution(kind, lo, hi)
