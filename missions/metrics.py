"""Flight metrics from a run's telemetry (DESIGN §7 ``metrics.json``): pure functions.

Everything is computed from the logged true attitude (``true_q*``), the trajectory
generator's command q_c (``cmd_q*``), the reference q_r (``ref_q*``) and the mission's events:

* tracking error: geodesic angle ‖q⁻¹ q_c‖ and ‖q⁻¹ q_r‖ (paper eq. 6) in degrees, RMS and
  max, over the whole flight and over each segment between adaptation switches;
* each reference step of the roll pulses: rise time to 90 % of the step, overshoot in % of the
  step, both on the true roll angle;
* each pulse: RMS and max error against q_c over its window (width + min(gap, width), i.e.
  0.7 s for the paper's 0.35 s pulses);
* each payload event: the steady roll / pitch offset and tilt against the reference;
* each adaptation switch: tilt before, the time until the tilt stays below 1°, steady tilt;
* hover offset before the first event; rotor saturation.

Over 400 lines on purpose: this is the one module that computes every claim (rise,
overshoot, errors, settling) and holds the paper's thresholds (``PAPER``); the flight tests,
the campaign criteria and the scorecard all import them from here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from missions.attitude_arrays import angle_between_deg, euler_zyx_deg

STEP_THRESHOLD_DEG = 0.5  # a change of the reference roll larger than this is a step
STEP_WINDOW_S = 0.35  # a step's response is judged until the next one (the paper's pulses)


@dataclass(frozen=True)
class PaperFigures:
    """The paper's claims for its flight tests, the thresholds every test and campaign judges
    against (Fig. 5: the set point is reached "in less than 0.2 s" -> 90 % rise within
    0.21 s, "very few overshoots" -> at most 6 %, the error against q_c over each pulse window
    at most 3 deg RMS and 4.5 deg max; Fig. 7, the payload absorbed: tilt below 1 deg)."""

    rise_time_s: float = 0.21
    overshoot_pct: float = 6.0
    rms_err_deg: float = 3.0
    max_err_deg: float = 4.5
    hover_tilt_deg: float = 1.0


PAPER = PaperFigures()
SETTLE_AFTER_EVENT_S = 2.0  # steady windows start this long after an event
U_SATURATED = 0.995  # an ESC command at or above this is a saturated rotor


class Telemetry:
    """Column arrays of a ``telemetry.csv`` (one row per control tick)."""

    def __init__(self, columns: Mapping[str, np.ndarray]):
        self._c = {k: np.asarray(v) for k, v in columns.items()}
        n = {len(v) for v in self._c.values()}
        if len(n) > 1:
            raise ValueError(f"telemetry columns of different lengths: {sorted(n)}")
        self.n = n.pop() if n else 0

    @classmethod
    def from_rows(cls, header: Sequence[str], data: np.ndarray) -> Telemetry:
        """From an N x len(header) array, e.g. ``missions.telemetry.join_logs``'s."""
        return cls({name: data[:, i] for i, name in enumerate(header)})

    @classmethod
    def from_csv(cls, path: str | Path) -> Telemetry:
        """From a telemetry file: ``telemetry.csv`` or ``telemetry.parquet`` (either name
        reads whichever form there is, ``hil_bridge.ticklog.read_ticklog``)."""
        from hil_bridge.ticklog import read_ticklog

        return cls.from_rows(*read_ticklog(path))

    def __contains__(self, name: str) -> bool:
        return name in self._c

    def column(self, name: str) -> np.ndarray:
        try:
            return self._c[name]
        except KeyError:
            raise KeyError(f"telemetry has no column {name!r}") from None

    def quat(self, prefix: str) -> np.ndarray:
        """(N, 4) quaternion from columns ``{prefix}qw .. {prefix}qz``."""
        return np.stack([self.column(f"{prefix}q{c}") for c in "wxyz"], axis=-1)

    @property
    def t_s(self) -> np.ndarray:
        return self.column("t_s")

    def names(self) -> list[str]:
        return list(self._c)


@dataclass(frozen=True)
class Step:
    """A step of the roll reference: at ``t_s`` from ``from_deg`` to ``to_deg``."""

    index: int
    t_s: float
    from_deg: float
    to_deg: float


def find_roll_steps(tel: Telemetry) -> list[Step]:
    ref = tel.column("ref_roll_deg")
    jumps = np.nonzero(np.abs(np.diff(ref)) > STEP_THRESHOLD_DEG)[0] + 1
    return [Step(int(i), float(tel.t_s[i]), float(ref[i - 1]), float(ref[i])) for i in jumps]


def step_response(
    tel: Telemetry, step: Step, end_index: int, roll_deg: np.ndarray | None = None
) -> dict[str, float | None]:
    """Rise time (to 90 %) and overshoot (% of the step) of the roll angle (default: the true
    roll) over one step."""
    roll_all = tel.column("true_roll_deg") if roll_deg is None else roll_deg
    roll = roll_all[step.index : end_index]
    t = tel.t_s[step.index : end_index]
    delta = step.to_deg - step.from_deg
    progress = (roll - step.from_deg) / delta
    reached = np.nonzero(progress >= 0.9)[0]
    rise = float(t[reached[0]] - step.t_s) if len(reached) else None
    overshoot = max(0.0, float(progress.max() - 1.0) * 100.0) if len(progress) else None
    return {"rise_time_s": rise, "overshoot_pct": overshoot}


@dataclass(frozen=True)
class StepFigures:
    """One roll step's response: at ``t_s`` from ``from_deg`` to ``to_deg``; ``rise_s`` to
    90 % (inf if never reached in the window); ``overshoot_pct`` of the step."""

    t_s: float
    from_deg: float
    to_deg: float
    rise_s: float
    overshoot_pct: float


def roll_step_figures(tel: Any, t0_s: float, t1_s: float, *, window_s: float = STEP_WINDOW_S,
                      source: str = "true_") -> list[StepFigures]:
    """Rise and overshoot of the roll (true, or the estimate's with ``source`` "est_") over
    ``window_s`` after every step of the reference roll in [t0, t1). ``tel``: a ``Telemetry``
    (or anything with ``t_s``, ``column``)."""
    t = tel.t_s
    roll = tel.column(f"{source}roll_deg")
    out = []
    for step in find_roll_steps(tel):
        if not t0_s <= step.t_s < t1_s:
            continue
        end = int(np.searchsorted(t, step.t_s + window_s))
        r = step_response(tel, step, end, roll)
        rise = math.inf if r["rise_time_s"] is None else r["rise_time_s"]
        out.append(StepFigures(step.t_s, step.from_deg, step.to_deg, rise, r["overshoot_pct"]))
    return out


def pulse_windows(t_start_s: float, count: int, width_s: float, gap_s: float,
                  window_s: float = 0.7) -> list[tuple[float, float]]:
    """[t0, t1) of each of ``count`` pulses from ``t_start_s``: ``window_s`` from its start."""
    return [(t_start_s + k * (width_s + gap_s), t_start_s + k * (width_s + gap_s) + window_s)
            for k in range(count)]


def window_error_deg(tel: Any, t0_s: float, t1_s: float, against: str = "cmd_",
                     source: str = "true_") -> tuple[float, float]:
    """RMS and max [deg] of the geodesic angle of the attitude (true, or ``source`` "est_") to
    q_c (or q_r, ``against`` "ref_") over [t0, t1)."""
    sl = _window(tel.t_s, t0_s, t1_s)
    err = angle_between_deg(tel.quat(source)[sl], tel.quat(against)[sl])
    return _rms(err), float(err.max())


def mean_over(tel: Any, name: str, t0_s: float, t1_s: float) -> float:
    """Mean of column ``name`` over [t0, t1)."""
    return float(np.mean(tel.column(name)[_window(tel.t_s, t0_s, t1_s)]))


def tilt_from_vertical_deg(tel: Any, source: str = "true_") -> np.ndarray:
    """Angle of the body z axis (true, or ``source`` "est_") from the vertical [deg]."""
    x, y = tel.column(f"{source}qx"), tel.column(f"{source}qy")
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def _window(t: np.ndarray, t0: float, t1: float) -> slice:
    i0 = int(np.searchsorted(t, t0 - 1e-9))
    i1 = int(np.searchsorted(t, t1 - 1e-9))
    return slice(i0, i1)


def _steady(t: np.ndarray, t0: float, t1: float) -> slice:
    """The steady part of the window [t0, t1) after an event at t0: from
    ``SETTLE_AFTER_EVENT_S`` (at most half the window) on."""
    return _window(t, t0 + min(SETTLE_AFTER_EVENT_S, 0.5 * (t1 - t0)), t1)


def _err_stats(err: np.ndarray, sl: slice, prefix: str) -> dict[str, float]:
    e = err[sl]
    return {
        f"rms_{prefix}_deg": _rms(e),
        f"max_{prefix}_deg": float(e.max()) if len(e) else float("nan"),
    }


def tilt_error_deg(tel: Telemetry, prefix: str = "true_") -> np.ndarray:
    """Angle between the body z axis (true, or ``prefix`` "est_") and the reference body z
    axis [deg] (yaw ignored)."""

    def z_axis(q: np.ndarray) -> np.ndarray:
        w, x, y, z = q.T
        return np.stack((2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)), -1)

    za, zr = z_axis(tel.quat(prefix)), z_axis(tel.quat("ref_"))
    cos = np.clip(np.sum(za * zr, axis=-1), -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def compute_metrics(
    tel: Telemetry, mission: Any, *, extra: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """All metrics of one flight as a JSON-ready dict.

    tel : the flight's telemetry from flight start. mission : ``missions.mission_file.Mission``
    (its events give the pulse windows and the payload / adaptation switch times).
    extra : run figures to include as they are (real-time factor, link counters ...).

    The attitude figures are computed on the true attitude (top level) and again on the
    vehicle's own estimate (``imu_estimate``: what the paper's figures show, "from IMU").
    """
    out: dict[str, Any] = {
        "mission": mission.name,
        "flight_s": float(tel.t_s[-1]) if tel.n else 0.0,
        "ticks": tel.n,
    }
    out.update(_attitude_metrics(tel, mission, "true_"))
    if all(f"est_q{c}" in tel for c in "wxyz"):
        out["imu_estimate"] = _attitude_metrics(tel, mission, "est_")
        est_err = angle_between_deg(tel.quat("true_"), tel.quat("est_"))
        out["estimation_error"] = {
            "rms_deg": _rms(est_err),
            "max_deg": float(est_err.max()) if tel.n else None,
        }
    if all(f"u{i}" in tel for i in range(1, 5)):
        u = np.stack([tel.column(f"u{i}") for i in range(1, 5)], -1)
        sat = np.any(u >= U_SATURATED, axis=-1)
        out["rotor_saturation_pct"] = float(100.0 * np.mean(sat)) if tel.n else 0.0
        out["u_max"] = float(u.max()) if tel.n else None
    if extra:
        out.update(extra)
    return _finite(out)


def _attitude_metrics(tel: Telemetry, mission: Any, prefix: str) -> dict[str, Any]:
    from controller.law.events import AdaptationSwitch, RollPulses
    from plant.model.events import AttachPayload, DetachPayload

    t = tel.t_s
    q = tel.quat(prefix)
    euler = euler_zyx_deg(q)
    roll, pitch = euler[:, 0], euler[:, 1]
    err_cmd = angle_between_deg(q, tel.quat("cmd_"))
    err_ref = angle_between_deg(q, tel.quat("ref_"))
    tilt_err = tilt_error_deg(tel, prefix)
    end_s = float(t[-1]) if len(t) else 0.0

    events = sorted([*mission.plant_events, *mission.controller_events], key=lambda e: e.t_us)
    event_times = [e.t_us * 1e-6 for e in events]

    def next_event_after(t0: float) -> float:
        later = [x for x in event_times if x > t0 + 1e-9]
        return min(later) if later else end_s

    out: dict[str, Any] = {}
    out["tracking"] = {
        "all": {
            **_err_stats(err_cmd, slice(None), "vs_cmd"),
            **_err_stats(err_ref, slice(None), "vs_ref"),
        },
        "segments": [],
    }
    switches = [e for e in mission.controller_events if isinstance(e, AdaptationSwitch)]
    bounds = [0.0] + [s.t_us * 1e-6 for s in switches] + [end_s]
    adaptive_now = bool(mission.controller.get("ADAPTIVE", False))
    for i in range(len(bounds) - 1):
        if i > 0:
            adaptive_now = switches[i - 1].enabled
        sl = _window(t, bounds[i], bounds[i + 1])
        out["tracking"]["segments"].append(
            {
                "t0_s": bounds[i],
                "t1_s": bounds[i + 1],
                "adaptive": adaptive_now,
                **_err_stats(err_cmd, sl, "vs_cmd"),
                **_err_stats(err_ref, sl, "vs_ref"),
            }
        )

    adaptive_col = tel.column("adaptive") if "adaptive" in tel else np.zeros(tel.n)
    steps = find_roll_steps(tel)
    out["steps"] = []
    for k, step in enumerate(steps):
        end_index = steps[k + 1].index if k + 1 < len(steps) else tel.n
        out["steps"].append(
            {
                "t_s": step.t_s,
                "from_deg": step.from_deg,
                "to_deg": step.to_deg,
                "adaptive": bool(adaptive_col[step.index]),
                **step_response(tel, step, end_index, roll),
            }
        )

    out["pulses"] = []
    for ev in mission.controller_events:
        if not isinstance(ev, RollPulses):
            continue
        width_s, gap_s = ev.width_us * 1e-6, ev.gap_us * 1e-6
        window_s = width_s + min(gap_s, width_s) if gap_s > 0 else width_s
        for k in range(ev.count):
            t0 = ev.t_us * 1e-6 + k * (width_s + gap_s)
            sl = _window(t, t0, min(t0 + window_s, end_s))
            i0 = sl.start if sl.start < tel.n else tel.n - 1
            out["pulses"].append(
                {
                    "t_s": t0,
                    "window_s": window_s,
                    "sign": 1 if (not ev.alternate or k % 2 == 0) else -1,
                    "adaptive": bool(adaptive_col[i0]) if tel.n else False,
                    **_err_stats(err_cmd, sl, "vs_cmd"),
                }
            )

    out["payload_events"] = []
    for ev in mission.plant_events:
        if not isinstance(ev, AttachPayload | DetachPayload):
            continue
        t0 = ev.t_us * 1e-6
        t1 = next_event_after(t0)
        sl = _steady(t, t0, t1)
        roll_off = roll[sl] - tel.column("ref_roll_deg")[sl]
        pitch_off = pitch[sl] - tel.column("ref_pitch_deg")[sl]
        out["payload_events"].append(
            {
                "t_s": t0,
                "action": "attach_payload" if isinstance(ev, AttachPayload) else "detach_payload",
                "window_s": [float(t[sl][0]) if len(t[sl]) else None, t1],
                "offset_roll_deg": _mean_or_none(roll_off),
                "offset_pitch_deg": _mean_or_none(pitch_off),
                "tilt_deg": _mean_or_none(tilt_err[sl]),
            }
        )

    out["adaptation_events"] = []
    for ev in switches:
        t0 = ev.t_us * 1e-6
        t1 = next_event_after(t0)
        before = _window(t, max(0.0, t0 - 1.0), t0)
        after = _window(t, t0, t1)
        tilt_after = tilt_err[after]
        above = np.nonzero(tilt_after >= 1.0)[0]
        if not len(tilt_after):
            below_1 = None
        elif not len(above):
            below_1 = 0.0
        elif above[-1] + 1 < len(tilt_after):
            below_1 = float(t[after][above[-1] + 1] - t0)
        else:
            below_1 = None  # never stays below 1 deg before the next event
        steady = _steady(t, t0, t1)
        out["adaptation_events"].append(
            {
                "t_s": t0,
                "enabled": ev.enabled,
                "tilt_before_deg": _mean_or_none(tilt_err[before]),
                "time_to_tilt_below_1deg_s": below_1,
                "steady_tilt_mean_deg": _mean_or_none(tilt_err[steady]),
                "steady_tilt_max_deg": float(np.max(tilt_err[steady]))
                if len(tilt_err[steady])
                else None,
            }
        )

    first_event = event_times[0] if event_times else end_s
    hover = _window(t, min(0.5, first_event / 2), first_event)
    out["hover"] = {
        "window_s": [float(t[hover][0]) if len(t[hover]) else None, first_event],
        "offset_roll_deg": _mean_or_none(roll[hover]),
        "offset_pitch_deg": _mean_or_none(pitch[hover]),
    }
    return out


def _mean_or_none(x: np.ndarray) -> float | None:
    return float(np.mean(x)) if len(x) else None


def summarize_steps(
    steps: Sequence[Mapping[str, Any]], *, adaptive: bool | None = None
) -> dict[str, float | None]:
    """Worst rise time and overshoot over the steps (optionally only with/without adaptation)."""
    sel = [s for s in steps if adaptive is None or s["adaptive"] == adaptive]
    rises = [s["rise_time_s"] for s in sel if s["rise_time_s"] is not None]
    overs = [s["overshoot_pct"] for s in sel if s["overshoot_pct"] is not None]
    return {
        "steps": len(sel),
        "rise_time_max_s": max(rises) if len(rises) == len(sel) and rises else None,
        "overshoot_max_pct": max(overs) if overs else None,
    }


def _finite(obj: Any) -> Any:
    """NaN and inf become None, so metrics.json is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj
