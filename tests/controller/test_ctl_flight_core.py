"""FlightCore without a plant: arming, disarmed output, mid-run arming, mission items,
parameters, telemetry, bad input (architecture §2, §3, §6)."""

from __future__ import annotations

import math

import pytest

from controller.core import flight_core as fc
from controller.core.flight_core import FlightCore
from controller.core.setup import VehicleSetup
from controller.core.vehicle_api import (
    MODE_MISSION,
    MODE_OFFBOARD,
    MODE_STABILIZED,
    OffboardSetpoint,
)
from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from controller.law import quat
from controller.law.events import AdaptationSwitch, HeightStep, RollPulses
from hil_bridge import records
from hil_bridge.records import ActuatorFrame, SensorFrame
from plant.model.baro import isa_pressure_Pa

G = 9.80665
M_N = (0.2163, 0.0113, 0.4332)


def _hover_frame(k: int, q=quat.IDENTITY, h: float = 1.5, gyro=(0.0, 0.0, 0.0)):
    fields = records.FIELDS_IMU | records.FIELDS_MAG | (records.FIELDS_BARO if k % 20 == 0
                                                        else 0)
    return SensorFrame((k + 1) * 1000, quat.rotate_inv(q, (0.0, 0.0, -G)), gyro,
                       quat.rotate_inv(q, M_N), isa_pressure_Pa(488.0 + h) * 0.01, 0.0,
                       488.0 + h, 15.0, fields)


def _core(**kw) -> FlightCore:
    return FlightCore(VehicleSetup(**kw))


def _ref_euler_deg(row: dict) -> tuple[float, float, float]:
    """ZYX Euler angles [deg] of the logged reference q_r (the log holds quaternions only)."""
    q = (row["ref_qw"], row["ref_qx"], row["ref_qy"], row["ref_qz"])
    return tuple(math.degrees(a) for a in quat.to_euler_zyx(q))  # type: ignore[return-value]


def test_the_log_row_holds_attitudes_as_quaternions_only():
    # GIVEN the vehicle log columns  THEN q_c and q_r are there, their Euler angles are not
    # (missions.telemetry derives them after the flight)
    for name in ("cmd_qw", "cmd_qz", "ref_qw", "ref_qz"):
        assert name in VEHICLE_LOG_COLUMNS
    assert not [c for c in VEHICLE_LOG_COLUMNS if c.endswith("_deg")]


def test_the_core_answers_with_the_links_actuator_record():
    # GIVEN an armed core WHEN it answers a tick THEN with hil_bridge.records.ActuatorFrame
    core = _core()
    core.arm()
    assert type(core.step(_hover_frame(0))) is ActuatorFrame


def test_disarmed_answers_all_zero_controls_without_the_armed_bit():
    # GIVEN a disarmed core  WHEN a sensor frame arrives
    core = _core()
    act = core.step(_hover_frame(0))
    # THEN it answers that frame with 16 zeros, mode without bit 128, lockstep flag set
    assert act.t_us == 1000 and act.controls == (0.0,) * 16
    assert not act.mode & records.MODE_FLAG_SAFETY_ARMED and act.flags == 1
    assert len(core.log_row()) == len(VEHICLE_LOG_COLUMNS)


def test_arming_before_data_flies_from_the_first_frame():
    # GIVEN a core armed before any sensor data (accepted: architecture §3)
    core = _core()
    assert core.arm().accepted
    tel = core.telemetry()
    assert tel.armed and not tel.hil_connected and tel.q_NB is None
    # WHEN the first frame arrives
    act = core.step(_hover_frame(0))
    # THEN it is answered armed, the flight starts on that tick, the rotors hold hover
    assert act.armed and core.t_start_us == 1000
    f = [core.design.thrust_coefficient_N_s2 * (core.design.esc_gain_rad_s * u
                                                + core.design.esc_offset_rad_s) ** 2
         for u in act.motors]
    assert sum(f) == pytest.approx(core.design.weight_N, rel=1e-6)
    assert core.log_row()[1] == 0  # mission time 0


def test_arming_mid_run_starts_from_the_current_state():
    # GIVEN a core that has run disarmed on a vehicle tilted by 8° at 2.3 m
    q = quat.from_euler_zyx(math.radians(8.0), 0.0, math.radians(40.0))
    core = _core(param_overrides={"ADAPTIVE": 1})
    for k in range(300):
        core.step(_hover_frame(k, q, h=2.3))
    # WHEN armed on the next tick
    core.arm()
    core.step(_hover_frame(300, q, h=2.3))
    row = dict(zip(VEHICLE_LOG_COLUMNS, core.log_row()))
    # THEN the command starts at the estimate, the height set point at the height, the
    # adaptive estimates at their design values, the reference level with the heading
    est = (row["est_qw"], row["est_qx"], row["est_qy"], row["est_qz"])
    cmd = (row["cmd_qw"], row["cmd_qx"], row["cmd_qy"], row["cmd_qz"])
    assert quat.angle_between(est, cmd) < 1e-9
    assert row["height_sp_m"] == pytest.approx(2.3, abs=0.02)
    assert row["height_sp_m"] == pytest.approx(row["height_est_m"], abs=1e-3)
    assert (row["lambda1_hat"], row["taud1_hat"]) == (core.design.lambda_D[0], 0.0)
    ref_roll, _, ref_yaw = _ref_euler_deg(row)
    assert ref_roll == 0.0 and ref_yaw == pytest.approx(40.0, abs=0.5)


def test_disarm_returns_to_zero_controls():
    # GIVEN a flying core  WHEN disarmed  THEN the next answer is all zeros, unarmed
    core = _core()
    core.arm()
    for k in range(10):
        core.step(_hover_frame(k))
    core.disarm()
    act = core.step(_hover_frame(10))
    assert act.controls == (0.0,) * 16 and not act.armed
    assert core.t_start_us is None


def test_sensor_time_must_increase():
    # GIVEN a frame already answered  WHEN it comes again  THEN a clear error, counted
    core = _core()
    core.step(_hover_frame(5))
    with pytest.raises(ValueError, match="does not follow"):
        core.step(_hover_frame(5))
    assert core.counters.non_increasing_time == 1


def test_non_finite_sensor_values_are_counted_and_skipped():
    # GIVEN an armed core and a frame with a NaN gyro
    core = _core()
    core.arm()
    for k in range(5):
        core.step(_hover_frame(k))
    q_before = core.estimator.q
    act = core.step(_hover_frame(5, gyro=(math.nan, 0.0, 0.0)))
    # THEN it is counted, the estimate is not touched, the answer is finite
    assert core.counters.bad_sensor_frames == 1
    assert core.estimator.q == q_before
    assert all(math.isfinite(u) for u in act.controls)


def test_mission_items_run_in_mission_mode_at_their_ticks():
    # GIVEN a mission loaded over the ground link API and the vehicle armed
    core = _core()
    assert core.mode == MODE_STABILIZED
    core.load_mission([HeightStep(50_000, 2.0), AdaptationSwitch(80_000, True),
                       RollPulses(100_000, math.radians(20.0), 20_000, 1, 0, True)])
    assert core.set_mode(MODE_MISSION).accepted
    core.arm()
    rows = []
    for k in range(150):
        core.step(_hover_frame(k))
        rows.append(dict(zip(VEHICLE_LOG_COLUMNS, core.log_row())))
    # THEN each runs on the first tick at or after its mission time
    assert rows[49]["height_sp_m"] != 2.0 and rows[50]["height_sp_m"] == 2.0
    assert rows[79]["adaptive"] == 0 and rows[80]["adaptive"] == 1
    assert core.params.get("ADAPTIVE") == 1
    assert _ref_euler_deg(rows[99])[0] == 0.0
    assert _ref_euler_deg(rows[100])[0] == pytest.approx(20.0)
    assert _ref_euler_deg(rows[120])[0] == 0.0
    assert core.pop_reached() == [0, 1, 2]
    assert core.telemetry().mission_current == 3


def test_mission_items_wait_outside_mission_mode():
    # GIVEN a mission but the vehicle in STABILIZED  WHEN flown past the items' times
    core = _core()
    core.load_mission([HeightStep(10_000, 2.0)])
    core.arm()
    for k in range(50):
        core.step(_hover_frame(k))
    # THEN nothing ran
    assert core.pop_reached() == [] and core.sequencer.height_sp_m != 2.0


def test_offboard_needs_a_set_point_and_flies_it():
    # GIVEN a flying core  WHEN offboard is asked without a set point  THEN it is refused
    core = _core()
    core.arm()
    core.step(_hover_frame(0))
    assert not core.set_mode(MODE_OFFBOARD).accepted
    # WHEN an attitude set point of 10° roll arrives and offboard is entered
    sp_q = quat.from_euler_zyx(math.radians(10.0), 0.0, 0.0)
    core.set_offboard_setpoint(OffboardSetpoint(1000, sp_q, None, 0.5))
    assert core.set_mode(MODE_OFFBOARD).accepted
    core.step(_hover_frame(1))
    row = dict(zip(VEHICLE_LOG_COLUMNS, core.log_row()))
    # THEN it is the reference, and the collective is half the rotors' maximum thrust
    assert _ref_euler_deg(row)[0] == pytest.approx(10.0)
    assert row["thrust_cmd_N"] == pytest.approx(0.5 * 4 * core.design.thrust_max_N, rel=1e-9)


def test_parameter_changes_take_effect_on_the_next_tick():
    # GIVEN a running core  WHEN ATT_KQ is set in the table and the core is told
    core = _core()
    core.arm()
    core.step(_hover_frame(0))
    core.params.set("ATT_KQ", 123.0)
    core.params.set("ATT_HYST", 0)
    core.step(_hover_frame(1))
    # THEN the law uses it (also without params_changed: the table's version is watched)
    assert core.law.k_q == 123.0 and core.law.switch is None


def test_adaptation_switch_is_refused_without_the_augmentation():
    # GIVEN a core built without MRAC  WHEN adaptation is asked  THEN refused with a reason
    core = FlightCore(VehicleSetup(), augment=False)
    res = core.set_adaptation(True)
    assert not res.accepted and "MRAC" in res.reason


def test_unavailable_law_is_refused_at_construction(monkeypatch):
    # GIVEN a build without the Lee law WHEN a setup asks for it THEN refused, naming it

    monkeypatch.delitem(fc.LAW_FACTORIES, "lee")
    with pytest.raises(ValueError, match="not available"):
        FlightCore(VehicleSetup(law="lee"))


@pytest.mark.parametrize("law", ["paper", "px4", "lee"])
def test_every_registered_law_builds(law):
    # GIVEN each law of the comparison WHEN a flight core is built with it THEN it is that law
    core = FlightCore(VehicleSetup(law=law))
    assert core.law.name == law


def test_the_streamed_command_is_the_one_the_tick_flew():
    # GIVEN an armed core in mission mode flying a 20° roll pulse (q_c moves every tick)
    core = _core()
    core.load_mission([RollPulses(10_000, math.radians(20.0), 50_000, 1, 0, True)])
    assert core.set_mode(MODE_MISSION).accepted
    core.arm()
    moved = 0
    for k in range(60):
        core.step(_hover_frame(k))
        row = dict(zip(VEHICLE_LOG_COLUMNS, core.log_row()))
        # THEN the telemetry's q_c (ATTITUDE_TARGET) is the logged command of that tick,
        # not the generator's state for the next one
        logged = tuple(row[f"cmd_q{c}"] for c in "wxyz")
        assert core.telemetry().q_NB_cmd == logged, k
        moved += core.generator.q_c != logged
    assert moved > 30  # the generator's state did run ahead on most ticks
