"""Closed-loop flight harness: FlightCore against the PyBullet plant over the in-memory link.

The very same MAVLink bytes cross ``memory_pair`` as over UDP/TCP: the plant's
``SimulatorEnd`` (strict lockstep) sends each tick's frames, the vehicle's ``ControllerEnd``
returns each sensor frame once, the core answers it, the plant applies the answer. The
vehicle is armed before the first frame (the runner's flow): flight start is tick 0.

``fly`` returns the joined per-tick logs as numpy columns (plant columns prefixed as they are,
vehicle columns as in ``VEHICLE_LOG_COLUMNS``; the vehicle's ``u1..u4`` become ``cmd_u1..``),
which ``missions.metrics`` (the one place of every figure and of the paper's thresholds)
judges as it judges a run's telemetry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from hil_bridge import ControllerEnd, MavLink, SimulatorEnd, memory_pair
from plant.physics.plant_log import PLANT_LOG_COLUMNS
from plant.physics.simulator import Simulator


@dataclass
class Flight:
    """Logs of one flight, from flight start, one row per tick."""

    columns: dict[str, np.ndarray]
    core: FlightCore
    counters: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def column(self, name: str) -> np.ndarray:
        """As ``missions.metrics.Telemetry.column``: the metrics functions take a Flight."""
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
