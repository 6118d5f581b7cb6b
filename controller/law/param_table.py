"""The parameter table: every gain and switch of the controller, by MAVLink-style name.

One ``ParamSpec`` per parameter (name of at most 16 characters, unit, default, range, type).
``ParamTable`` holds the current values and refuses what is outside the range; the vehicle
process exposes it over the MAVLink parameter protocol, mission files set it through their
``[controller]`` table (names matched without regard to case).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Literal

ParamKind = Literal["float", "int"]
MAX_NAME_LEN = 16


class ParamError(ValueError):
    """A parameter name or value that the table refuses; the message says what is allowed."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter.

    name : MAVLink param_id, at most 16 characters, upper case by convention.
    default, min_value, max_value : in ``unit``; ``kind == "int"`` takes whole numbers
        (booleans are int 0/1).
    unit : human unit string ("rad/s", "1", "bool", ...).
    description : one line.
    """

    name: str
    default: float
    min_value: float
    max_value: float
    unit: str
    description: str
    kind: ParamKind = "float"

    def __post_init__(self) -> None:
        if not self.name or len(self.name) > MAX_NAME_LEN:
            raise ParamError(f"parameter name {self.name!r}: 1..{MAX_NAME_LEN} characters")
        if not self.min_value <= self.default <= self.max_value:
            raise ParamError(
                f"parameter {self.name}: default {self.default} outside "
                f"[{self.min_value}, {self.max_value}]"
            )
        if self.kind == "int" and any(
            v != int(v) for v in (self.default, self.min_value, self.max_value)
        ):
            raise ParamError(f"parameter {self.name}: int parameter with non-integer bounds")

    def check(self, value: float) -> float | int:
        """Return ``value`` converted to the parameter's kind, or raise ParamError."""
        if isinstance(value, bool):
            value = int(value)
        if not isinstance(value, int | float) or math.isnan(value) or math.isinf(value):
            raise ParamError(f"parameter {self.name}: {value!r} is not a finite number")
        if self.kind == "int":
            if value != int(value):
                raise ParamError(f"parameter {self.name}: {value!r} is not a whole number")
            value = int(value)
        else:
            value = float(value)
        if not self.min_value <= value <= self.max_value:
            raise ParamError(
                f"parameter {self.name}: {value!r} outside the allowed range "
                f"[{self.min_value:g}, {self.max_value:g}] {self.unit}"
            )
        return value


class ParamTable:
    """Current values of a fixed, ordered set of parameters.

    The order of ``specs`` is the MAVLink ``param_index``. ``version`` increases on every
    accepted change, so a consumer can rebuild its gains only when something changed.
    """

    def __init__(self, specs: Iterable[ParamSpec]) -> None:
        self._specs: list[ParamSpec] = list(specs)
        self._index: dict[str, int] = {}
        for i, spec in enumerate(self._specs):
            key = spec.name.upper()
            if key in self._index:
                raise ParamError(f"duplicate parameter name {spec.name}")
            self._index[key] = i
        self._values: list[float | int] = [s.default for s in self._specs]
        self.version = 0

    def __len__(self) -> int:
        return len(self._specs)

    def __iter__(self) -> Iterator[ParamSpec]:
        return iter(self._specs)

    def __contains__(self, name: str) -> bool:
        return name.upper() in self._index

    def spec(self, name: str) -> ParamSpec:
        return self._specs[self.index(name)]

    def spec_at(self, index: int) -> ParamSpec:
        return self._specs[index]

    def index(self, name: str) -> int:
        try:
            return self._index[name.upper()]
        except KeyError:
            raise ParamError(
                f"unknown parameter {name!r}; known: {', '.join(s.name for s in self._specs)}"
            ) from None

    def get(self, name: str) -> float | int:
        return self._values[self.index(name)]

    def set(self, name: str, value: float) -> float | int:
        """Set one value (range-checked); returns the stored value."""
        i = self.index(name)
        checked = self._specs[i].check(value)
        if checked != self._values[i]:
            self._values[i] = checked
            self.version += 1
        return checked

    def update(self, values: Mapping[str, float], *, source: str = "") -> None:
        """Set several values; all are checked before any is stored."""
        checked = {}
        for name, value in values.items():
            try:
                checked[self.index(name)] = self._specs[self.index(name)].check(value)
            except ParamError as exc:
                raise ParamError(f"{source}{': ' if source else ''}{exc}") from None
        for i, v in checked.items():
            if self._values[i] != v:
                self._values[i] = v
                self.version += 1

    def values(self) -> dict[str, float | int]:
        return {s.name: v for s, v in zip(self._specs, self._values)}
