"""The simulated vehicle against physics: hover trim, torque signs per geometry profile,
specific force, start protocol and stream rates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from plant_helpers import actuator, fly

from hil_bridge.records import FIELDS_BARO, FIELDS_IMU, FIELDS_MAG
from plant.model.params import GEOMETRIES, VehicleParams
from plant.model.setup import PlantSetup
from plant.physics.plant_log import PLANT_LOG_COLUMNS

COL = {name: i for i, name in enumerate(PLANT_LOG_COLUMNS)}


def _col(rows, name):
    return np.array([r[COL[name]] for r in rows])


@pytest.mark.parametrize("rate_hz", [1000, 250])
def test_hover_command_holds_the_vehicle_still(make_sim, rate_hz):
    # GIVEN a hover start (at 1 kHz, and at 250 Hz with 4 physics sub-steps) WHEN the
    # computed hover command is answered for 2 s THEN the vertical acceleration stays below
    # 0.02 m/s² and the rotors at sqrt(m g / (4 c_f))
    sim = make_sim(PlantSetup(start="hover", start_height_m=1.5, rate_hz=rate_hz))
    v = sim.setup.vehicle
    u = v.hover_command()
    rows = fly(sim, (u, u, u, u), 2 * rate_hz)
    a_d = np.diff(_col(rows, "vel_d_m_s")) / sim.dt_s
    assert np.max(np.abs(a_d)) < 0.02
    w_expected = math.sqrt(v.mass_kg * v.gravity_m_s2 / (4.0 * v.thrust_coefficient_N_s2_rad2))
    for i in range(1, 5):
        assert np.allclose(_col(rows, f"rotor{i}_rad_s"), w_expected, rtol=0.005)


def test_hover_command_spins_the_rotors_up_to_hover_speed_from_the_ground(make_sim):
    # GIVEN the vehicle on the ground WHEN the hover command is held for 10 T_M THEN each
    # rotor reaches sqrt(m g / (4 c_f)) within 0.5 %
    sim = make_sim(PlantSetup(start="ground"))
    v = sim.setup.vehicle
    u = v.hover_command()
    fly(sim, (u, u, u, u), 500)
    w_expected = math.sqrt(v.mass_kg * v.gravity_m_s2 / (4.0 * v.thrust_coefficient_N_s2_rad2))
    assert np.allclose(sim.rotors.speeds_rad_s, w_expected, rtol=0.005)


def _pair_command(sim, selected) -> tuple[float, ...]:
    u_h = sim.setup.vehicle.hover_command()
    return tuple(u_h + 0.05 if sel else u_h for sel in selected)


def _angular_acceleration(sim, rows) -> np.ndarray:
    w = np.array([[r[COL["true_p_rad_s"]], r[COL["true_q_rad_s"]], r[COL["true_r_rad_s"]]]
                  for r in rows])
    return (w[-1] - w[-2]) / sim.dt_s


def _expected_angular_acceleration(sim, row) -> np.ndarray:
    """J⁻¹ τ of M (13) with the rotor speeds of ``row`` (ω ≈ 0, no gyroscopic term)."""
    v = sim.setup.vehicle
    f = np.array([v.thrust_coefficient_N_s2_rad2 * row[COL[f"rotor{i}_rad_s"]] ** 2
                  for i in range(1, 5)])
    m = np.array(sim.geometry.allocation_matrix(v.moment_coefficient_m))
    return (m @ f)[:3] / np.array(v.inertia_kg_m2)


@pytest.mark.parametrize("geometry", GEOMETRIES)
def test_more_thrust_on_the_right_pair_rolls_left(make_sim, geometry):
    # GIVEN a hover WHEN the rotors with y > 0 (right) get more thrust THEN the roll
    # acceleration is negative (FRD) and equals J⁻¹ M f (13) within 1 %
    sim = make_sim(PlantSetup(geometry=geometry))
    right = [p[1] > 0 for p in sim.geometry.rotor_positions_B_m]
    rows = fly(sim, _pair_command(sim, right), 30)
    alpha = _angular_acceleration(sim, rows)
    assert alpha[0] < 0 and abs(alpha[0]) > 100 * max(abs(alpha[1]), abs(alpha[2]))
    assert alpha[0] == pytest.approx(_expected_angular_acceleration(sim, rows[-2])[0], rel=0.01)


@pytest.mark.parametrize("geometry", GEOMETRIES)
def test_more_thrust_on_the_front_pair_pitches_nose_up(make_sim, geometry):
    # GIVEN a hover WHEN the rotors with x > 0 (front) get more thrust THEN the pitch
    # acceleration is positive (nose up) and equals J⁻¹ M f (13) within 1 %
    sim = make_sim(PlantSetup(geometry=geometry))
    front = [p[0] > 0 for p in sim.geometry.rotor_positions_B_m]
    rows = fly(sim, _pair_command(sim, front), 30)
    alpha = _angular_acceleration(sim, rows)
    assert alpha[1] > 0 and alpha[1] > 100 * max(abs(alpha[0]), abs(alpha[2]))
    assert alpha[1] == pytest.approx(_expected_angular_acceleration(sim, rows[-2])[1], rel=0.01)


@pytest.mark.parametrize("geometry", GEOMETRIES)
def test_more_thrust_on_the_plus_moment_pair_yaws_right(make_sim, geometry):
    # GIVEN a hover WHEN the pair whose reaction moment is +b_z gets more thrust THEN the yaw
    # acceleration is positive and equals J⁻¹ M f (13) within 1 %
    sim = make_sim(PlantSetup(geometry=geometry))
    plus = [s > 0 for s in sim.geometry.moment_signs]
    rows = fly(sim, _pair_command(sim, plus), 30)
    alpha = _angular_acceleration(sim, rows)
    assert alpha[2] > 0 and alpha[2] > 100 * max(abs(alpha[0]), abs(alpha[1]))
    assert alpha[2] == pytest.approx(_expected_angular_acceleration(sim, rows[-2])[2], rel=0.01)


def test_motor_step_response_has_the_time_constant_t_m(make_sim):
    # GIVEN the vehicle on the ground with rotors at idle WHEN u steps 0 -> 0.4 THEN the
    # logged rotor speed is first order with T_M = 50 ms within 2 %
    sim = make_sim(PlantSetup(start="ground"))
    fly(sim, (0.0,) * 4, 400)  # armed idle: 100 rad/s
    rows = fly(sim, (0.4,) * 4, 151)[1:]  # row k holds the speed at the start of its tick
    w = _col(rows, "rotor1_rad_s")
    t = sim.dt_s * np.arange(1, len(w) + 1)
    w_f = 738.0 * 0.4 + 100.0
    slope = np.polyfit(t, np.log(w_f - w), 1)[0]
    assert -1.0 / slope == pytest.approx(0.05, rel=0.02)


def test_vehicle_at_rest_on_the_ground_senses_minus_g(make_sim):
    # GIVEN the vehicle resting on the ground, disarmed WHEN 2 s pass THEN the true specific
    # force is (0, 0, −g) FRD (contact force included; 1e-4 m/s² is 0.3 % of the accel
    # noise σ) and the rates are zero
    sim = make_sim(PlantSetup(start="ground"))
    g = sim.setup.vehicle.gravity_m_s2
    for _ in range(2000):
        sim.advance(actuator(sim.t_us, (0.0,) * 4, armed=False))
        assert sim.specific_force_B_m_s2 == pytest.approx((0.0, 0.0, -g), abs=1e-4)
        assert sim.state.omega_B_rad_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)


def test_imu_on_the_ground_reads_minus_g_within_its_noise(make_sim):
    # GIVEN the vehicle at rest on the ground WHEN 2000 IMU samples (1 kHz) are taken THEN
    # accel averages (0, 0, −9.81) and gyro 0 within the bias and 4 σ/√N, and the sample
    # standard deviations match the configured densities within 10 %
    sim = make_sim(PlantSetup(start="ground", seed=11))
    s = sim.setup.sensors
    acc, gyr = [], []
    for _ in range(2000):
        sim.advance(actuator(sim.t_us, (0.0,) * 4, armed=False))
        sensor = sim.frames()[0]
        acc.append(sensor.accel_B_m_s2)
        gyr.append(sensor.gyro_B_rad_s)
    acc, gyr = np.array(acc), np.array(gyr)
    sa = s.accel_noise_density_m_s2_sqrtHz / math.sqrt(1e-3)
    sg = s.gyro_noise_density_rad_s_sqrtHz / math.sqrt(1e-3)
    n = len(acc)
    bias_a = 4 * s.accel_bias_turn_on_m_s2
    bias_g = 4 * s.gyro_bias_turn_on_rad_s
    assert np.allclose(acc.mean(axis=0), (0.0, 0.0, -9.81), atol=bias_a + 4 * sa / math.sqrt(n)
                       + 0.01)
    assert np.allclose(gyr.mean(axis=0), 0.0, atol=bias_g + 4 * sg / math.sqrt(n))
    # without the turn-on bias the residual is pure noise
    assert np.allclose(acc.mean(axis=0) - sim.imu.accel_bias_m_s2, (0, 0, -9.80665),
                       atol=4 * sa / math.sqrt(n))
    assert np.allclose(acc.std(axis=0), sa, rtol=0.1)
    assert np.allclose(gyr.std(axis=0), sg, rtol=0.1)


def test_specific_force_in_flight_is_thrust_over_mass(make_sim):
    # GIVEN a hover start WHEN disarmed (rotors spin down, vehicle falls) THEN the sensed
    # specific force is (0, 0, −Σf/m) each tick: gravity is not felt in free fall
    sim = make_sim(PlantSetup(start="hover", start_height_m=20.0))
    u = sim.setup.vehicle.hover_command()
    fly(sim, (u,) * 4, 5)
    for _ in range(300):
        thrust_before = sum(sim.rotors.thrusts_N())
        sim.advance(actuator(sim.t_us, (0.0,) * 4, armed=False))
        expected = -thrust_before / sim.setup.vehicle.mass_kg
        assert sim.specific_force_B_m_s2 == pytest.approx((0.0, 0.0, expected), abs=1e-6)


def test_hover_start_holds_the_vehicle_until_the_first_armed_frame(make_sim):
    # GIVEN a hover start WHEN disarmed frames answer for 1 s THEN the vehicle stays at its
    # start pose with the rotors at trim, no mission time runs; the first armed frame starts
    # the flight on that tick
    sim = make_sim(PlantSetup(start="hover", start_height_m=2.0))
    w_h = sim.setup.vehicle.hover_rotor_speed_rad_s()
    fly(sim, (0.0,) * 4, 1000, armed=False)
    assert sim.state.p_N_m == (0.0, 0.0, -2.0) and sim.state.v_N_m_s == (0.0, 0.0, 0.0)
    assert sim.rotors.speeds_rad_s == [w_h] * 4
    assert sim.mission_time_us is None and not sim.started
    t_first = sim.t_us
    u = sim.setup.vehicle.hover_command()
    sim.advance(actuator(sim.t_us, (u,) * 4))
    assert sim.t_start_us == t_first and sim.mission_time_us == sim.dt_us


def test_ground_start_disarmed_spins_down_and_rests(make_sim):
    # GIVEN a ground start with the rotors at idle WHEN disarmed THEN they spin down to 0 and
    # the vehicle stays on the ground
    sim = make_sim(PlantSetup(start="ground"))
    fly(sim, (0.0,) * 4, 500)  # armed idle
    assert sim.rotors.speeds_rad_s[0] == pytest.approx(100.0, rel=1e-3)
    fly(sim, (0.5,) * 4, 500, armed=False)
    assert max(sim.rotors.speeds_rad_s) < 100.0 * math.exp(-9.0)
    assert sim.state.p_N_m[2] == pytest.approx(-0.04, abs=1e-3)


def test_boot_ticks_advance_time_with_the_vehicle_held(make_sim):
    # GIVEN a fresh simulator WHEN 10 boot-phase ticks pass THEN time_usec advances by dt
    # each, strictly, from dt_us on, and nothing moves
    sim = make_sim(PlantSetup(rate_hz=250))
    times = [sim.frames()[0].t_us]
    for _ in range(10):
        sim.advance_held()
        times.append(sim.frames()[0].t_us)
    assert times == [4000 * (k + 1) for k in range(11)]
    assert sim.state.p_N_m == (0.0, 0.0, -1.5)


@pytest.mark.parametrize("rate_hz", [1000, 250])
def test_sensor_streams_run_at_their_rates(make_sim, rate_hz):
    # GIVEN a simulator at rate_hz WHEN 2 s of ticks pass THEN HIL_SENSOR carries mag at
    # 100 Hz and baro at 50 Hz (their fields_updated bits), HIL_GPS comes at 10 Hz and
    # HIL_STATE_QUATERNION at 200 Hz; IMU bits are always set
    sim = make_sim(PlantSetup(rate_hz=rate_hz))
    counts = {"mag": 0, "baro": 0, "gps": 0, "truth": 0}
    n = 2 * rate_hz
    for _ in range(n):
        sensor, gps, truth = sim.frames()
        assert sensor.fields_updated & FIELDS_IMU == FIELDS_IMU
        counts["mag"] += sensor.fields_updated & FIELDS_MAG == FIELDS_MAG
        counts["baro"] += sensor.fields_updated & FIELDS_BARO == FIELDS_BARO
        counts["gps"] += gps is not None
        counts["truth"] += truth is not None
        sim.advance_held()
    assert counts == {"mag": 200, "baro": 100, "gps": 20, "truth": 400}


def test_message_interval_request_sets_the_ground_truth_rate(make_sim):
    # GIVEN the default 200 Hz ground truth WHEN SET_MESSAGE_INTERVAL asks 115 every
    # 10 000 µs, then −1, then 0 THEN it streams at 100 Hz, then not, then 200 Hz again
    sim = make_sim(PlantSetup())

    def count(ticks=1000):
        n = 0
        for _ in range(ticks):
            sim.advance_held()
            n += sim.frames()[2] is not None
        return n

    assert sim.set_stream_interval(115, 10_000)
    assert count() == 100
    sim.set_stream_interval(115, -1)
    assert count() == 0
    sim.set_stream_interval(115, 0)
    assert count() == 200
    assert not sim.set_stream_interval(30, 1000)


def test_gps_and_truth_carry_the_true_state(make_sim):
    # GIVEN a hover start at 1.5 m WHEN frames are read THEN the ground truth has the true
    # attitude and altitude (home + 1.5 m), and the GPS altitude agrees within 5 σ
    sim = make_sim(PlantSetup(start_height_m=1.5))
    sensor, gps, truth = sim.frames()
    s = sim.setup.sensors
    assert truth.q_NB == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12)
    assert truth.alt_m == pytest.approx(s.home_alt_m + 1.5, abs=1e-9)
    assert (truth.lat_deg, truth.lon_deg) == pytest.approx((s.home_lat_deg, s.home_lon_deg))
    assert gps.alt_m == pytest.approx(s.home_alt_m + 1.5, abs=5 * sim.gps.epv_m)
    assert sensor.pressure_alt_m == pytest.approx(s.home_alt_m + 1.5, abs=0.5)


def test_vehicle_params_reach_the_physics(make_sim):
    # GIVEN a heavier vehicle WHEN hovering at its own hover command THEN it still holds
    # height: the mass and c_f of VehicleParams are the ones PyBullet flies
    v = VehicleParams(mass_kg=1.2, inertia_kg_m2=(9e-3, 9e-3, 1.6e-2))
    sim = make_sim(PlantSetup(vehicle=v))
    u = v.hover_command()
    rows = fly(sim, (u,) * 4, 500)
    assert abs(rows[-1][COL["vel_d_m_s"]]) < 1e-6
