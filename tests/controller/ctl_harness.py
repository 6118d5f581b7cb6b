"""Closed-loop flight harness: FlightCore against the PyBullet plant over the in-memory link.

The very same MAVLink bytes cross ``memory_pair`` as over UDP/TCP: the plant's
``SimulatorEnd`` (strict lockstep) sends each tick's frames, the vehicle's ``ControllerEnd``
returns each sensor frame once, the core answers it, the plant applies the answer. The
vehicle is armed before the first frame (the runner's flow): flight start is tick 0.

``fly`` returns the joined per-tick logs as numpy columns (plant columns prefixed as they are,
vehicle columns as in ``VEHICLE_LOG_COLUMNS``; the vehicle's ``u1..u4`` become ``cmd_u1..``),
plus a few metric helpers used by the acceptance tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controller.core.flight_core import VEHICLE_LOG_COLUMNS, FlightCore
from controller.core.setup import VehicleSetup
from hil_bridge import ControllerEnd, MavLink, SimulatorEnd, memory_pair
from plant.physics.simulator import PLANT_LOG_COLUMNS, Simulator


@dataclass
class Flight:
    """Logs of one flight, from flight start, one row per tick."""

    columns: dict[str, np.ndarray]
    core: FlightCore
    counters: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["mission_t_us"] * 1e-6

    def quat(self, prefix: str) -> np.ndarray:
        return np.stack([self.columns[f"{prefix}q{c}"] for c in "wxyz"], axis=-1)


def fly(plant_setup, vehicle_setup: VehicleSetup, *, truth_interval_us: int | None = None,
        augment: bool = True, core: FlightCore | None = None) -> Flight:
    """Fly ``plant_setup`` (its duration) with a FlightCore of ``vehicle_setup``."""
    a, b = memory_pair("flight")
    sim_link = MavLink(a, system_id=1, component_id=200)
    veh_link = MavLink(b, system_id=1, component_id=1)
    sim_end = SimulatorEnd(sim_link, policy="strict")
    ctl = ControllerEnd(veh_link, heartbeat=None)
    if core is None:
        core = FlightCore(vehicle_setup, augment=augment)
    core.arm()
    plant_rows: list[tuple] = []
    veh_rows: list[tuple] = []
    with Simulator(plant_setup) as sim:
        if truth_interval_us is not None:
            sim.set_stream_interval(115, truth_interval_us)
        while not sim.finished:
            sensor, gps, truth = sim.frames()
            extras = tuple(x for x in (gps, truth) if x is not None)
            sim_end.send_tick(sensor, extras)
            s = ctl.poll(0.0)
            if s is None:
                raise AssertionError(f"no sensor frame on the vehicle side at {sensor.t_us} µs")
            ctl.answer(core.tick(s, ctl.latest_truth, ctl.latest_gps, veh_rows.append))
            reply = sim_end.poll_reply(0.0)
            if reply is None:
                raise AssertionError(f"no reply on the plant side at {sensor.t_us} µs")
            sim.advance(reply)
            plant_rows.append(sim.truth_row())
        accel_bias = sim.imu.accel_bias_m_s2
    cols: dict[str, np.ndarray] = {}
    p = np.array(plant_rows, dtype=float)
    v = np.array(veh_rows, dtype=float)
    if not np.array_equal(p[:, 0], v[:, 0]):
        raise AssertionError("plant and vehicle rows do not join on t_us")
    for i, name in enumerate(PLANT_LOG_COLUMNS):
        cols[name] = p[:, i]
    for i, name in enumerate(VEHICLE_LOG_COLUMNS):
        key = f"cmd_{name}" if name in ("u1", "u2", "u3", "u4") else name
        cols[key] = v[:, i]
    for src in ("true_", "est_", "cmd_", "ref_"):  # the vehicle logs quaternions only
        w, x, y, z = (cols[f"{src}q{c}"] for c in "wxyz")
        cols[f"{src}roll_deg"] = np.degrees(np.arctan2(2 * (w * x + y * z),
                                                       1 - 2 * (x * x + y * y)))
        cols[f"{src}pitch_deg"] = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))
        cols[f"{src}yaw_deg"] = np.degrees(np.arctan2(2 * (w * z + x * y),
                                                      1 - 2 * (y * y + z * z)))
    cols["height_m"] = -cols["pos_d_m"]
    counters = {"link_vehicle": veh_link.counters.snapshot(), "core": core.counters.as_dict(),
                "accel_bias_m_s2": accel_bias}
    return Flight(cols, core, counters)


# -- metrics ---------------------------------------------------------------------------------
def angle_deg(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Geodesic angle ‖qa⁻¹ qb‖_SO(3) (paper eq. 6) row-wise [deg]."""
    aw, ax, ay, az = qa.T
    bw, bx, by, bz = qb.T
    ew = aw * bw + ax * bx + ay * by + az * bz
    ex = aw * bx - ax * bw - ay * bz + az * by
    ey = aw * by + ax * bz - ay * bw - az * bx
    ez = aw * bz - ax * by + ay * bx - az * bw
    return np.degrees(2 * np.arctan2(np.sqrt(ex * ex + ey * ey + ez * ez), np.abs(ew)))


def tilt_deg(f: Flight, source: str = "true_") -> np.ndarray:
    """Angle of the body z axis from the vertical [deg], of the true attitude or the
    estimate (``source`` "est_")."""
    x, y = f[f"{source}qx"], f[f"{source}qy"]
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


@dataclass(frozen=True)
class StepFigures:
    t_step_s: float
    from_deg: float
    to_deg: float
    rise_s: float  # time to 90 % of the step (inf if never)
    overshoot_pct: float


def roll_steps(f: Flight, t0_s: float, t1_s: float, *, window_s: float = 0.35,
               source: str = "true_") -> list[StepFigures]:
    """Figures of every step of the reference roll in [t0, t1): rise to 90 % and overshoot
    of the roll (true, or the estimate's with ``source`` "est_"), over ``window_s`` after the
    step (the next step comes after 0.35 s)."""
    t = f.t_s
    ref = f["ref_roll_deg"]
    roll = f[f"{source}roll_deg"]
    jumps = np.nonzero(np.abs(np.diff(ref)) > 0.5)[0] + 1
    out = []
    for i in jumps:
        if not t0_s <= t[i] < t1_s:
            continue
        a, b = ref[i - 1], ref[i]
        sl = (t >= t[i]) & (t < t[i] + window_s)
        prog = (roll[sl] - a) / (b - a)
        reached = np.nonzero(prog >= 0.9)[0]
        rise = float(t[sl][reached[0]] - t[i]) if len(reached) else math.inf
        out.append(StepFigures(float(t[i]), float(a), float(b), rise,
                               max(0.0, float(prog.max() - 1.0) * 100.0)))
    return out


def pulse_windows(t_start_s: float, count: int, width_s: float, gap_s: float,
                  window_s: float = 0.7) -> list[tuple[float, float]]:
    return [(t_start_s + k * (width_s + gap_s), t_start_s + k * (width_s + gap_s) + window_s)
            for k in range(count)]


def window_error(f: Flight, t0: float, t1: float, against: str = "cmd_",
                 source: str = "true_") -> tuple[float, float]:
    """RMS and max of the attitude's (true, or ``source`` "est_") angle to q_c (or q_r,
    ``against`` "ref_") over [t0, t1) [deg]."""
    sl = (f.t_s >= t0) & (f.t_s < t1)
    err = angle_deg(f.quat(source)[sl], f.quat(against)[sl])
    return float(np.sqrt(np.mean(err ** 2))), float(err.max())


def mean_over(f: Flight, name: str, t0: float, t1: float) -> float:
    sl = (f.t_s >= t0) & (f.t_s < t1)
    return float(np.mean(f[name][sl]))
