"""Flying a vehicle that is not ours (``quadhil run --vehicle URL``: a board on a serial line,
a vehicle on another machine): its side of the flight, from its MAVLink telemetry.

``StreamRecorder`` subscribes through MAVSDK to what a quadhil-type vehicle streams — the
estimate (ATTITUDE_QUATERNION), the trajectory generator's command q_c (ATTITUDE_TARGET), Θ̂,
Λ̂, τ̂_d (NAMED_VALUE_FLOAT) — and asks for the attitude streams at 250 Hz. Their
``time_boot_ms`` is the vehicle's clock, which in HIL is the plant's simulation time (an
autopilot sets its clock from HIL_SENSOR). ``vehicle_log_from_stream`` then writes the
vehicle log the telemetry join needs, one row per plant tick: each streamed value held from
its sample on (zero-order hold), the reference q_r rebuilt from the mission's events by the
same sequencer the vehicle runs, and NaN for what the vehicle does not stream (model error,
torques, saturation). The rows are as fine as the stream: fly such missions in real time.
"""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path
from typing import Any

import numpy as np

from controller.law import quat
from controller.law.events import AdaptationSwitch
from controller.law.sequencer import Sequencer
from hil_bridge.ticklog import read_ticklog, write_csv
from missions.telemetry import FROM_VEHICLE

STREAM_RATE_HZ = 250.0
ESTIMATE_NAMES = tuple(f"{p}{i}" for p in ("theta", "lambda", "taud") for i in (1, 2, 3))
# what the telemetry join needs of a vehicle log
VEHICLE_COLUMNS = ("t_us", "mission_t_us", *FROM_VEHICLE)


class StreamRecorder:
    """The vehicle's attitude, command and adaptive-estimate streams, as they arrive."""

    def __init__(self, system: Any) -> None:
        from mavsdk.plugins.mavlink_direct import MavlinkDirect

        self._direct = MavlinkDirect(system)
        self._lock = threading.Lock()
        self.attitude: list[tuple[float, ...]] = []  # (t_ms, w, x, y, z, p, q, r)
        self.target: list[tuple[float, ...]] = []  # (t_ms, w, x, y, z, p, q, r)
        self.estimates: dict[str, list[tuple[float, float]]] = {n: [] for n in ESTIMATE_NAMES}
        self._handles = [
            self._direct.subscribe_message("ATTITUDE_QUATERNION", self._on_attitude),
            self._direct.subscribe_message("ATTITUDE_TARGET", self._on_target),
            self._direct.subscribe_message("NAMED_VALUE_FLOAT", self._on_named),
        ]
        self._ask_rates()

    def _ask_rates(self) -> None:
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        for msg_id in (31, 83):  # ATTITUDE_QUATERNION, ATTITUDE_TARGET
            fields = {
                "target_system": 1,
                "target_component": 1,
                "command": 511,
                "confirmation": 0,
                "param1": msg_id,
                "param2": 1e6 / STREAM_RATE_HZ,
                "param3": 0,
                "param4": 0,
                "param5": 0,
                "param6": 0,
                "param7": 0,
            }
            self._direct.send_command(
                MavlinkMessage("COMMAND_LONG", 245, 190, 1, 1, json.dumps(fields))
            )

    def _on_attitude(self, msg: Any, _ud: Any) -> None:
        f = json.loads(msg.fields_json)
        row = (
            float(f["time_boot_ms"]),
            f["q1"],
            f["q2"],
            f["q3"],
            f["q4"],
            f["rollspeed"],
            f["pitchspeed"],
            f["yawspeed"],
        )
        with self._lock:
            self.attitude.append(row)

    def _on_target(self, msg: Any, _ud: Any) -> None:
        f = json.loads(msg.fields_json)
        q = f["q"]
        row = (
            float(f["time_boot_ms"]),
            q[0],
            q[1],
            q[2],
            q[3],
            f["body_roll_rate"],
            f["body_pitch_rate"],
            f["body_yaw_rate"],
        )
        with self._lock:
            self.target.append(row)

    def _on_named(self, msg: Any, _ud: Any) -> None:
        f = json.loads(msg.fields_json)
        name = str(f["name"]).rstrip("\x00")
        if name in self.estimates:
            with self._lock:
                self.estimates[name].append((float(f["time_boot_ms"]), float(f["value"])))

    def save(self, path: str | Path) -> None:
        with self._lock:
            doc = {"attitude": self.attitude, "target": self.target, "estimates": self.estimates}
        Path(path).write_text(json.dumps(doc), encoding="utf-8")

    def close(self) -> None:
        for h in self._handles:
            self._direct.unsubscribe_message(h)
        self._handles = []


def _hold(t_us: np.ndarray, samples: list[tuple[float, ...]], width: int) -> np.ndarray:
    """(N, width) values of ``samples`` (t_ms first) held from each sample on; NaN before."""
    out = np.full((len(t_us), width), math.nan)
    if not samples:
        return out
    s = np.array(sorted(samples), dtype=float)
    idx = np.searchsorted(s[:, 0] * 1000.0, t_us, side="right") - 1
    ok = idx >= 0
    out[ok] = s[idx[ok], 1 : 1 + width]
    return out


def vehicle_log_from_stream(
    plant_csv: str | Path,
    stream_json: str | Path,
    mission: Any,
    out_csv: str | Path,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    yaw_rad: float | None = None,
) -> int:
    """Write the vehicle log (``VEHICLE_COLUMNS``) at the plant's ticks; returns its rows.

    t_start_us : the tick of mission time 0 (default: the vehicle's first armed answer);
    t_end_us : leave out the ticks after it (default: none); yaw_rad : the heading q_r
    holds (default: the true heading at mission time 0). An autopilot that takes off
    itself (``missions.ardupilot_flight``) starts the mission after its takeoff."""
    header, plant = read_ticklog(plant_csv)
    col = {c: i for i, c in enumerate(header)}
    t_us = plant[:, col["t_us"]]
    armed = plant[:, col["armed"]]
    armed_at = np.nonzero(armed > 0.5)[0]
    if not len(armed_at):
        raise ValueError(f"{plant_csv}: the vehicle never flew armed")
    # the vehicle's flight start: its first armed answer; in real time the plant applies a
    # command one tick after the frame it answers (causal zero-order hold), in lockstep at once
    delay_us = 1_000_000 // mission.rate_hz if mission.mode == "realtime" else 0
    t_start = t_us[armed_at[0]] - delay_us if t_start_us is None else t_start_us
    stream = json.loads(Path(stream_json).read_text(encoding="utf-8"))
    est = _hold(t_us, [tuple(r) for r in stream["attitude"]], 7)
    cmd = _hold(t_us, [tuple(r) for r in stream["target"]], 7)
    hats = np.stack(
        [_hold(t_us, [tuple(r) for r in stream["estimates"][n]], 1)[:, 0] for n in ESTIMATE_NAMES],
        -1,
    )

    # q_r: the sequencer the vehicle runs, on the mission's events, from the flight start
    seq = Sequencer()
    seq.load(mission.controller_events)
    if yaw_rad is None:
        i0 = armed_at[0] if t_start_us is None else min(
            int(np.searchsorted(t_us, t_start)), len(t_us) - 1)
        yaw_rad = quat.to_euler_zyx(tuple(plant[i0, [col[f"true_q{c}"] for c in "wxyz"]]))[2]
    seq.hold(0.0, 0.0, yaw_rad, None)
    adaptive_now = bool(mission.controller.get("ADAPTIVE", 0))
    n = len(t_us)
    ref = np.full((n, 4), math.nan)
    adaptive = np.zeros(n)
    for i in range(n):
        mt = int(t_us[i] - t_start)
        if mt < 0:
            continue
        if t_end_us is not None and t_us[i] > t_end_us:
            break  # left out below
        for ev in seq.step(mt):
            if isinstance(ev, AdaptationSwitch):
                adaptive_now = ev.enabled
        ref[i] = quat.from_euler_zyx(seq.roll_ref_rad, seq.pitch_rad, seq.yaw_rad)
        adaptive[i] = 1.0 if adaptive_now else 0.0
    cols = {"t_us": t_us, "mission_t_us": t_us - t_start, "adaptive": adaptive, "armed": armed}
    for src, held in (("est", est), ("cmd", cmd)):
        names = [f"{src}_q{c}" for c in "wxyz"] + [f"{src}_{a}_rad_s" for a in "pqr"]
        cols.update(zip(names, held.T))
    cols.update(zip([f"ref_q{c}" for c in "wxyz"], ref.T))
    cols.update(zip([f"{name}_hat" for name in ESTIMATE_NAMES], hats.T))
    nan = np.full(n, math.nan)  # not streamed: model error, torques, saturation, height
    rows = np.stack([cols.get(c, nan) for c in VEHICLE_COLUMNS], -1)
    if t_end_us is not None:
        rows = rows[t_us <= t_end_us]
    write_csv(out_csv, VEHICLE_COLUMNS, rows)
    return len(rows)
