"""The C flight core against the Python one on the paths the flight tests do not take: the
ground-truth estimator (HIL_STATE_QUATERNION, propagated over its age) in a closed-loop
in-memory flight, and offboard attitude / rate set points and HOLD on a synthetic stream. The
bounds are those of test_fw_law_b2b.py (see its docstring for why)."""

from __future__ import annotations

import dataclasses

import numpy as np

from controller.bench import _stream
from controller.core import c_law
from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.core.vehicle_api import MODE_HOLD, MODE_OFFBOARD, OffboardSetpoint
from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from controller.law.quat import from_euler_zyx
from missions.mission_file import load_mission

EPS = float(np.finfo(np.float32).eps)
COL = {c: i for i, c in enumerate(VEHICLE_LOG_COLUMNS)}
EST = [COL[c] for c in ("est_qw", "est_qx", "est_qy", "est_qz", "est_p_rad_s", "est_q_rad_s",
                        "est_r_rad_s")]
CMD = [COL[c] for c in ("cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz")]
U = [COL[c] for c in ("u1", "u2", "u3", "u4")]


def _thrusts(design, rows):
    return design.thrust_coefficient_N_s2 * (
        design.esc_offset_rad_s + design.esc_gain_rad_s * rows) ** 2


def test_truth_estimator_flies_as_the_python_core(law_lib):
    # GIVEN the nominal pulses with the ground-truth estimator, 3.5 s (the first pulse)
    from plant.process.memory_flight import run_memory

    mission = load_mission("nominal-pulses")
    setup = dataclasses.replace(mission.vehicle_setup(), estimator="truth")
    py, cc = FlightCore(setup), c_law.CFlightCore(law_lib, setup)
    py.arm()
    cc.arm()
    rows_py, rows_c = [], []

    def answer(sensor, truth, gps):
        act = py.step(sensor, truth)
        cc.step(sensor, truth)
        rows_py.append(py.log_row())
        rows_c.append(cc.log_row())
        return act

    # WHEN the Python core flies it and the C core is stepped on the same frames and truths
    run_memory(mission.plant_setup(), answer, max_ticks=3500)
    p, c = np.array(rows_py, dtype=float), np.array(rows_c, dtype=float)
    armed = p[:, COL["armed"]] == 1
    # THEN the estimate is the truth as float32 carries it, propagated the same way
    assert np.nanmax(np.abs(p[:, EST] - c[:, EST])) <= 500 * 4 * EPS
    assert np.nanmax(np.abs(p[:, COL["height_est_m"]] - c[:, COL["height_est_m"]])) <= 1e-4
    assert np.nanmax(np.abs(p[:, CMD] - c[:, CMD])) <= 1e-4
    assert np.max(np.abs(_thrusts(setup.design, p[armed][:, U])
                         - _thrusts(setup.design, c[armed][:, U]))) <= 0.05
    # and both counted the same ticks (none with stale truth: it comes with every frame)
    assert cc.counters() == py.counters


def test_offboard_set_points_and_hold_fly_as_the_python_core(law_lib):
    # GIVEN both cores armed on the synthetic bench stream (rolling, pitching, GPS, baro)
    frames, gps = _stream(2400)
    setup = VehicleSetup()
    py, cc = FlightCore(setup), c_law.CFlightCore(law_lib, setup)
    py.arm()
    cc.arm()
    att = OffboardSetpoint(0, from_euler_zyx(0.2, -0.1, 0.3), None, 0.45)
    rates = OffboardSetpoint(0, None, (0.5, -0.2, 0.1), 0.5)
    rows_py, rows_c = [], []
    for k, f in enumerate(frames):
        # WHEN an attitude set point (600), a rate set point (1200) and HOLD (1800) are given
        for core in (py, cc):
            if k == 600:
                core.set_offboard_setpoint(att)
                core.set_mode(MODE_OFFBOARD)
            elif k == 1200:
                core.set_offboard_setpoint(rates)
            elif k == 1800:
                core.set_mode(MODE_HOLD)
            if k in gps:
                core.set_gps(gps[k])
            core.step(f, None)
        rows_py.append(py.log_row())
        rows_c.append(cc.log_row())
    p, c = np.array(rows_py, dtype=float), np.array(rows_c, dtype=float)
    # THEN reference, command and motors agree tick by tick (the b2b bounds)
    ref = [COL[n] for n in ("ref_qw", "ref_qx", "ref_qy", "ref_qz")]
    assert np.nanmax(np.abs(p[:, ref] - c[:, ref])) <= 1e-5
    assert np.nanmax(np.abs(p[:, CMD] - c[:, CMD])) <= 1e-4
    assert np.max(np.abs(_thrusts(setup.design, p[:, U]) - _thrusts(setup.design, c[:, U]))) <= 0.05
    # and each phase did what it says: the reference is the set point, then held level
    assert np.allclose(p[900, ref], att.q_NB_sp, atol=1e-9)
    assert abs(p[2300, COL["ref_qx"]]) < 1e-9 and abs(p[2300, COL["ref_qy"]]) < 1e-9
    t_c = cc.telemetry_record()
    assert (t_c.mode.main, t_c.mode.sub) == (MODE_HOLD.main, MODE_HOLD.sub)
    assert not np.allclose(p[1100, CMD], p[1700, CMD], atol=1e-3)  # the rates moved q_c
