"""telemetry.csv from the two tick logs: the join, and the Euler angles derived after the flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from controller.law import quat
from hil_bridge.ticklog import TickLog, read_ticklog
from missions.telemetry import TELEMETRY_COLUMNS, euler_zyx_deg_libm, merge_logs
from plant.physics.plant_log import PLANT_LOG_COLUMNS


def test_libm_euler_angles_equal_the_flight_core_conversion_bit_for_bit():
    # GIVEN random unit quaternions, some near the ZYX singularity (pitch ±90°)
    rng = np.random.default_rng(4)
    q = rng.standard_normal((2000, 4))
    q[:20] = [
        (math.cos(0.25 * math.pi), 0.0, math.sin(0.25 * math.pi) * s, 1e-9)
        for s in np.linspace(-1.0, 1.0, 20)
    ]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    # WHEN converted as a whole array
    got = euler_zyx_deg_libm(q)
    # THEN every angle is exactly what controller.law.quat.to_euler_zyx and math.degrees give
    want = np.array([[math.degrees(a) for a in quat.to_euler_zyx(tuple(r))] for r in q])
    assert got.dtype == np.float64
    assert np.array_equal(got, want)


def _logs(tmp_path, q_c, q_r, ticks=5, start_tick=2):
    """A plant and a vehicle log of ``ticks`` ticks, the flight starting at ``start_tick``."""
    plant = TickLog(tmp_path / "plant.csv", PLANT_LOG_COLUMNS)
    vehicle = TickLog(tmp_path / "vehicle.csv", VEHICLE_LOG_COLUMNS)
    for k in range(ticks):
        t = (k + 1) * 1000
        p = dict.fromkeys(PLANT_LOG_COLUMNS, 0.0)
        p.update(t_us=t, true_qw=1.0, pos_d_m=-1.5)
        plant.append(tuple(p[c] for c in PLANT_LOG_COLUMNS))
        v = dict.fromkeys(VEHICLE_LOG_COLUMNS, 0.0)
        v.update(t_us=t, mission_t_us=(k - start_tick) * 1000)
        v.update(zip(("cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz"), q_c))
        v.update(zip(("ref_qw", "ref_qx", "ref_qy", "ref_qz"), q_r))
        vehicle.append(tuple(v[c] for c in VEHICLE_LOG_COLUMNS))
    plant.close()
    vehicle.close()


def test_command_and_reference_euler_angles_are_derived_from_their_quaternions(tmp_path):
    # GIVEN logs whose command is a 20° roll and whose reference is 10° pitch, 30° yaw
    q_c = quat.from_euler_zyx(math.radians(20.0), 0.0, 0.0)
    q_r = quat.from_euler_zyx(0.0, math.radians(10.0), math.radians(30.0))
    _logs(tmp_path, q_c, q_r)
    # WHEN joined
    rows = merge_logs(tmp_path / "plant.csv", tmp_path / "vehicle.csv", tmp_path / "t.csv")
    columns, data = read_ticklog(tmp_path / "t.csv")
    col = {c: data[:, i] for i, c in enumerate(columns)}
    # THEN the columns of DESIGN §7 carry those angles, from flight start on
    assert columns == list(TELEMETRY_COLUMNS) and rows == 3
    assert list(col["t_s"]) == [0.0, 0.001, 0.002]
    assert col["cmd_roll_deg"] == pytest.approx([20.0] * 3, abs=1e-12)
    assert col["cmd_pitch_deg"] == pytest.approx([0.0] * 3, abs=1e-12)
    assert col["ref_pitch_deg"] == pytest.approx([10.0] * 3, abs=1e-12)
    assert col["ref_yaw_deg"] == pytest.approx([30.0] * 3, abs=1e-12)
    assert col["ref_roll_deg"] == pytest.approx([0.0] * 3, abs=1e-12)
    assert list(col["height_m"]) == [1.5] * 3
