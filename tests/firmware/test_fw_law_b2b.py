"""Back to back, MIL vs SIL: the paper's flight tests 1 and 2 flown in memory by the Python
flight core (controller.core.flight_core.FlightCore) while the C flight core (firmware/law, host
shared library) is stepped on the very same sensor stream (HIL_SENSOR, HIL_GPS), tick by
tick; every output of the two is compared on every tick of the whole flight.

Why these bounds (float32 against float64 arithmetic, ε = 1.19e-7):
* the inputs are identical (the HIL link carries float32), so every difference is rounding:
  a few roundings of ε relative per operation and tick;
* a contracting state forgets old rounding: its difference stays below the worst-case linear
  sum of ~4 ε per tick over its time constant. The attitude filter contracts at k_P = 2 rad/s
  (500 ticks): |Δq̂| <= 500 · 4ε ≈ 2.4e-4, likewise |Δω̂| (rad/s, O(1) rates) and the gyro bias;
  the generator (20) at its slowest pole ω0 (D − √(D² − 1)) = 7.5 rad/s (133 ticks):
  |Δq_c| <= 1e-4 (and |Δω_c| <= 1e-3 rad/s for rates up to ~5 rad/s);
* the adaptive estimates do NOT contract in a replay: the plant does not answer the C core's
  commands, and (32) makes the C core's own predictor (36) insensitive to its estimates
  (ℓ Λ_D τ*_c with τ*_c ∝ 1/ℓ, τ̂_d cancelled by τ_c), so their rounding accumulates without a
  restoring force: |ΔΘ̂| <= 2 N ε θ_max, |ΔΛ̂|/Λ̂ <= 2 N ε, |Δτ̂_d| <= 2 N ε τ_d,max, N the
  adaptive ticks (two roundings per update);
* the thrust-effectiveness estimate κ̂ of the height hold is such a neutral mode too (the
  measured specific force does not see the C core's thrust), so a 10 µm difference of the
  height set point (float32 resolution of 490 m AMSL: 3e-5 m) drifts the collective by
  ~2 mN/s: |ΔF_z| <= 0.1 N over these flights (1.3 % of the weight);
* motor commands are compared as the rotor thrusts they command, f = c_f,D (c_u0 + c_u1 u)²:
  the ESC map's slope at idle (≈ 1 per N) would turn a 10 mN difference into 0.01 of u. Per
  rotor |Δf| <= 0.05 N: the collective drift above over 4 rotors plus the Λ̂ bound times the
  largest roll torque (2e-3 · 5.6 N per rotor) and the κ̂ drift, with 2x margin;
* decisions taken on float thresholds (the allocation's saturation flags, the gates) may
  differ on a tick where a value sits within rounding of the threshold: at most 5 ticks a
  flight.
"""

from __future__ import annotations

import numpy as np
import pytest

from controller.core import c_law
from controller.core.flight_core import FlightCore
from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from missions.mission_file import load_mission

pytestmark = pytest.mark.slow
EPS = float(np.finfo(np.float32).eps)
COL = {c: i for i, c in enumerate(VEHICLE_LOG_COLUMNS)}


def _cols(*names: str) -> list[int]:
    return [COL[n] for n in names]


def _fly(lib, name: str) -> dict:
    """Fly ``name`` in memory with the Python core; then the C core on its sensor stream."""
    from plant.process.memory_flight import run_memory

    mission = load_mission(name)
    setup = mission.vehicle_setup()
    assert setup.estimator == "filter"  # the flight tests fly the filter: no truth to replay
    py = FlightCore(setup)
    assert py.arm().accepted
    frames, fixes, py_rows = [], [], []
    last_fix = [None]

    def answer(sensor, truth, gps):
        new = gps is not None and gps is not last_fix[0]
        if gps is not None:
            py.set_gps(gps)
            last_fix[0] = gps
        act = py.step(sensor, truth)
        frames.append(sensor)
        fixes.append(gps if new else None)
        py_rows.append(py.log_row())
        return act

    run_memory(mission.plant_setup(), answer)
    cc = c_law.CFlightCore(lib, setup)
    assert cc.arm() == c_law.FC_OK
    c = cc.replay(frames, fixes)
    p = np.array(py_rows, dtype=float)
    return {
        "py": p,
        "c": c,
        "design": setup.design,
        "name": name,
        "adaptive_ticks": int(p[:, COL["adaptive"]].sum()),
        "telemetry": (py.telemetry(), cc.telemetry_record()),
        "reached": (py.pop_reached(), cc.pop_reached()),
    }


@pytest.fixture(scope="module", params=["flight-test-1", "flight-test-2"])
def flight(request, law_lib):
    return _fly(law_lib, request.param)


def _max_diff(f: dict, cols: list[int]) -> float:
    d = np.abs(f["py"][:, cols] - f["c"][:, cols])
    return float(np.nanmax(d))


def test_both_cores_fly_the_same_ticks_in_the_same_state(flight):
    p, c = flight["py"], flight["c"]
    # THEN time, mission time, armed and adaptive flags are identical on every tick
    cols = _cols("t_us", "mission_t_us", "armed", "adaptive")
    assert np.array_equal(p[:, cols], c[:, cols])
    # and both log NaN in the same places (nothing missing, nothing invented)
    assert np.array_equal(np.isnan(p), np.isnan(c))
    assert flight["adaptive_ticks"] > 5000  # the flight did adapt


def test_estimate_agrees(flight):
    # the attitude filter contracts at k_P: 500 ticks of ~4 roundings (module docstring)
    bound = 500 * 4 * EPS
    assert _max_diff(flight, _cols("est_qw", "est_qx", "est_qy", "est_qz")) <= bound
    assert _max_diff(flight, _cols("est_p_rad_s", "est_q_rad_s", "est_r_rad_s")) <= bound
    assert (
        _max_diff(flight, _cols("gyro_bias1_rad_s", "gyro_bias2_rad_s", "gyro_bias3_rad_s"))
        <= bound
    )
    # height: float32 resolution at 490 m AMSL (3e-5 m) filtered, 1e-4 m
    assert _max_diff(flight, _cols("height_est_m")) <= 1e-4


def test_command_agrees(flight):
    # the generator (20) contracts at its slowest pole (133 ticks)
    assert _max_diff(flight, _cols("cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz")) <= 1e-4
    assert _max_diff(flight, _cols("cmd_p_rad_s", "cmd_q_rad_s", "cmd_r_rad_s")) <= 1e-3


def test_adaptive_estimates_agree(flight):
    n = flight["adaptive_ticks"]
    p, c = flight["py"], flight["c"]
    th = _cols("theta1_hat", "theta2_hat", "theta3_hat")
    lam = _cols("lambda1_hat", "lambda2_hat", "lambda3_hat")
    assert _max_diff(flight, th) <= 2 * n * EPS * 0.98
    assert float(np.max(np.abs(p[:, lam] - c[:, lam]) / p[:, lam])) <= 2 * n * EPS
    assert _max_diff(flight, _cols("taud1_hat", "taud2_hat", "taud3_hat")) <= 2 * n * EPS * 60


def test_motor_commands_agree_as_rotor_thrusts(flight):
    d = flight["design"]
    u = _cols("u1", "u2", "u3", "u4")

    def thrust(rows):
        return d.thrust_coefficient_N_s2 * (d.esc_offset_rad_s + d.esc_gain_rad_s * rows) ** 2

    p, c = flight["py"][:, u], flight["c"][:, u]
    armed = flight["py"][:, COL["armed"]] == 1
    assert float(np.max(np.abs(thrust(p[armed]) - thrust(c[armed])))) <= 0.05
    assert np.all(c[~armed] == 0.0)  # disarmed ticks: all zero, as the Python core
    assert _max_diff(flight, _cols("thrust_cmd_N")) <= 0.1


def test_saturation_decisions_agree(flight):
    s = COL["saturation"]
    differ = int(np.sum(flight["py"][:, s] != flight["c"][:, s]))
    assert differ <= 5
    assert int(np.sum(flight["py"][:, s] != 0)) > 10  # the flights do saturate


def test_telemetry_and_mission_progress_agree_at_the_end(flight):
    # GIVEN both cores after the whole flight  THEN the ground link's snapshot is the same
    py, c = flight["telemetry"]
    assert (c.armed, c.adaptive, c.landed) == (py.armed, py.adaptive, py.landed)
    assert (c.mode.main, c.mode.sub) == (py.mode.main, py.mode.sub)
    assert (c.mission_current, c.mission_count) == (py.mission_current, py.mission_count)
    assert c.has_estimate and c.has_command and c.has_height and c.hil_connected
    assert np.allclose(c.q_NB[:], py.q_NB, atol=1e-4)
    assert np.allclose(c.omega_B_rad_s[:], py.omega_B_rad_s, atol=1e-4)
    assert np.allclose(c.q_NB_cmd[:], py.q_NB_cmd, atol=1e-4)
    assert np.allclose(c.omega_B_cmd_rad_s[:], py.omega_B_cmd_rad_s, atol=1e-3)
    f_total_max = 4.0 * flight["design"].thrust_max_N
    assert c.thrust_cmd == pytest.approx(py.thrust_cmd, abs=0.1 / f_total_max)  # |ΔF_z| bound
    assert c.height_m == pytest.approx(py.height_m, abs=1e-4)
    assert np.allclose(c.theta_hat[:], py.theta_hat, atol=1e-3)
    assert np.allclose(c.lambda_hat[:], py.lambda_hat, rtol=3e-3)
    assert np.allclose(c.tau_d_hat[:], py.tau_d_hat, atol=0.2)
    assert np.allclose(c.accel_B_m_s2[:], py.accel_B_m_s2, atol=0.0)
    # and the mission items were reached in the same order (MISSION_ITEM_REACHED)
    assert flight["reached"][1] == flight["reached"][0] and flight["reached"][0]

