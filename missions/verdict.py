"""The verdict of one flight: did it fly as planned, and if not, when and why (pure functions).

    verdict = judge_flight(tel, link=LinkHealth.from_plant_summary(summary))
    verdict.status            # "ok" | "lost control" | "link lost" | "aborted"
    verdict.line()            # "lost control at t = 3.214 s: attitude error 97.3° ..."

Judged from the truth (``missions.metrics.Telemetry``: true attitude against the trajectory
generator's command q_c, height against its setpoint) and from the link counters:

* ``lost control``: the geodesic error ‖q⁻¹ q_c‖ stays above ``max_error_vs_cmd_deg`` for
  ``sustained_s`` or more, or the vehicle is on the ground (height below ``ground_m``) after
  having flown (height at or above ``airborne_m``) while its height setpoint is in the air, or
  the true attitude is not a number;
* ``link lost``: the plant stopped the rotors for lack of actuator frames (real time) or the
  HIL peer left before the end; the cause wins over what the fall did to the attitude;
* ``aborted``: the run did not reach its end (signal, timeout, a process died); a loss of
  control seen in the part that was flown is reported instead, since it says more.

``FlightVerdict`` is the typed record other layers read (the runner, campaigns, the CLIs);
``as_dict`` / ``from_dict`` are its ``metrics.json`` form (key ``verdict``, and ``status``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from missions.attitude_arrays import angle_between_deg

OK, LOST_CONTROL, LINK_LOST, ABORTED = "ok", "lost control", "link lost", "aborted"
STATUSES = (OK, LOST_CONTROL, LINK_LOST, ABORTED)


@dataclass(frozen=True)
class VerdictLimits:
    """Where a flight stops being under control.

    max_error_vs_cmd_deg : attitude error against q_c [deg] that may not last ``sustained_s``
        [s] (a pulse of the paper's flight tests peaks near 10°; a flip is 180°).
    ground_m : below this height [m] the vehicle is on the ground; airborne_m : at or above
        it the vehicle has flown (a height setpoint is never below 0.2 m).
    """

    max_error_vs_cmd_deg: float = 60.0
    sustained_s: float = 0.25
    ground_m: float = 0.1
    airborne_m: float = 0.2


@dataclass(frozen=True)
class FlightVerdict:
    """status : one of ``STATUSES``; reason : what was seen ("" when ok); t_s : mission time
    [s] when it was first seen (None when it has no time, e.g. a run aborted before flight)."""

    status: str
    reason: str = ""
    t_s: float | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"flight status {self.status!r} is not one of {STATUSES}")

    @property
    def ok(self) -> bool:
        return self.status == OK

    def line(self) -> str:
        """One human line: ``ok`` or ``<status> at t = <t> s: <reason>``."""
        if self.ok:
            return OK
        when = f" at t = {self.t_s:.3f} s" if self.t_s is not None else ""
        return f"{self.status}{when}" + (f": {self.reason}" if self.reason else "")

    def as_dict(self) -> dict[str, Any]:
        return {"status": self.status, "reason": self.reason, "t_s": self.t_s}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FlightVerdict:
        return cls(str(d["status"]), str(d.get("reason") or ""), d.get("t_s"))


@dataclass(frozen=True)
class LinkHealth:
    """What the link counters say about a flight: ``lost`` a reason (None: the link held),
    ``t_s`` when (None: unknown)."""

    lost: str | None = None
    t_s: float | None = None

    @classmethod
    def from_plant_summary(cls, summary: Mapping[str, Any] | None) -> LinkHealth:
        """From the plant's ``--summary-json`` document (its ``verdict``, see
        ``plant.process.simulator_link.plant_verdict``); None or no verdict: the link held."""
        v = (summary or {}).get("verdict") or {}
        if v.get("status") == LINK_LOST:
            return cls(f"plant: {v.get('reason') or 'link lost'}", v.get("t_s"))
        return cls()


def _first_sustained(mask: np.ndarray, t_s: np.ndarray, min_s: float) -> int | None:
    """Index where the first run of True starts that lasts ``min_s`` or more, or lasts to the
    end of the log (the flight ended in it); None: no such run."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts = np.nonzero(edges == 1)[0]
    ends = np.nonzero(edges == -1)[0] - 1  # inclusive
    for s, e in zip(starts, ends, strict=True):
        if t_s[e] - t_s[s] >= min_s or e == len(mask) - 1:
            return int(s)
    return None


def judge_truth(tel: Any, limits: VerdictLimits = VerdictLimits()) -> FlightVerdict | None:
    """The loss of control the truth shows (None: none). ``tel``: ``missions.metrics
    .Telemetry`` with ``t_s``, ``true_q*``, ``cmd_q*`` and (optionally) ``height_m``,
    ``height_sp_m``."""
    if not tel.n:
        return None
    t = np.asarray(tel.t_s, dtype=float)
    q = tel.quat("true_")
    bad = ~np.isfinite(q).all(axis=-1)
    found: list[FlightVerdict] = []
    if bad.any():
        i = int(np.argmax(bad))
        found.append(FlightVerdict(LOST_CONTROL, "the true attitude is not a number", float(t[i])))
    err = angle_between_deg(np.where(bad[:, None], 1.0, q), tel.quat("cmd_"))
    high = np.nan_to_num(err, nan=180.0) > limits.max_error_vs_cmd_deg
    i = _first_sustained(high, t, limits.sustained_s)
    if i is not None:
        j = i + int(np.argmax(np.nan_to_num(err[i:], nan=180.0)))
        found.append(
            FlightVerdict(
                LOST_CONTROL,
                f"attitude error to the command above {limits.max_error_vs_cmd_deg:g}° for "
                f"{limits.sustained_s:g} s or more (up to {float(err[j]):.1f}° at t = "
                f"{float(t[j]):.3f} s)",
                float(t[i]),
            )
        )
    if "height_m" in tel:
        h = np.asarray(tel.column("height_m"), dtype=float)
        sp = (
            np.asarray(tel.column("height_sp_m"), dtype=float)
            if "height_sp_m" in tel
            else np.full_like(h, np.inf)
        )
        flown = np.maximum.accumulate(np.nan_to_num(h, nan=-np.inf)) >= limits.airborne_m
        down = flown & (h < limits.ground_m) & (sp >= limits.airborne_m)
        if down.any():
            k = int(np.argmax(down))
            found.append(
                FlightVerdict(
                    LOST_CONTROL,
                    f"on the ground (height {float(h[k]):.3f} m) with the height setpoint at "
                    f"{float(sp[k]):.2f} m",
                    float(t[k]),
                )
            )
    return min(found, key=lambda v: v.t_s) if found else None


def judge_flight(
    tel: Any,
    *,
    link: LinkHealth = LinkHealth(),
    aborted: str | None = None,
    limits: VerdictLimits = VerdictLimits(),
) -> FlightVerdict:
    """The verdict of a flight (see the module docstring). ``tel`` may be None (nothing
    flown); ``aborted``: why the run did not reach its end (None: it did)."""
    control = judge_truth(tel, limits) if tel is not None else None
    if link.lost is not None:
        return FlightVerdict(LINK_LOST, link.lost, link.t_s)
    if control is not None:
        return control
    if aborted is not None:
        t = float(tel.t_s[-1]) if tel is not None and tel.n else None
        return FlightVerdict(ABORTED, aborted, t)
    return FlightVerdict(OK)


def plant_verdict(
    result: Any, *, link_lost: str | None = None, aborted: str | None = None
) -> FlightVerdict:
    """The plant's verdict of a run (``result``: ``plant.process.simulator_link
    .PlantRunResult``): what its own truth and link
    say (it knows neither the command nor the reference, so only a fall counts as a loss of
    control). link_lost / aborted : why the run stopped early, if it did."""
    mt = result.mission_time_s
    if result.link_losses:
        return FlightVerdict(
            LINK_LOST, f"no actuator frame for the link-loss time, rotors stopped "
            f"({result.link_losses} time{'s' if result.link_losses > 1 else ''})",
            result.first_link_loss_s)
    if link_lost is not None:
        return FlightVerdict(LINK_LOST, link_lost, mt)
    if result.ground_hit is not None:
        t, h = result.ground_hit
        return FlightVerdict(LOST_CONTROL, f"came down to the ground (height {h:.3f} m) "
                             "after having flown", t)
    if aborted is not None:
        return FlightVerdict(ABORTED, aborted, mt)
    return FlightVerdict(OK)


def vehicle_verdict(vehicle: Any) -> FlightVerdict:
    """What the vehicle process saw (``vehicle``: ``controller.vehicle.process.Vehicle``):
    link lost (no HIL_SENSOR for its ``link_timeout_s`` once flying, or none at all: a
    vehicle that never heard a plant did not fly), else ok (the truth is the plant's)."""
    if vehicle.core.counters.ticks == 0:
        return FlightVerdict(LINK_LOST, f"no HIL_SENSOR received on {vehicle.hil_url} (no "
                             "plant there, or it sent nothing this vehicle accepts)")
    if vehicle.first_loss_in_flight_s is not None:
        n = vehicle.links_lost
        return FlightVerdict(
            LINK_LOST, f"no HIL_SENSOR for {vehicle.link_timeout_s:g} s "
            f"({n} time{'s' if n > 1 else ''})", vehicle.first_loss_in_flight_s)
    return FlightVerdict(OK)
