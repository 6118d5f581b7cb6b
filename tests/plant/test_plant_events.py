"""Plant events at exact ticks of mission time: a physical payload (mass, centre of mass,
inertia with products), disturbances, motor efficiency; and bit-identical repeat runs."""

from __future__ import annotations

import numpy as np
import pytest
from plant_helpers import actuator, fly

from plant.model import frames
from plant.model.events import (
    AttachPayload,
    DetachPayload,
    Disturbance,
    MotorEfficiency,
    PlantEventError,
)
from plant.model.frames import BodyState
from plant.model.params import VehicleParams
from plant.model.payload import MassProperties, add_point_mass, vehicle_mass_properties
from plant.model.setup import PlantSetup, SetupError
from plant.physics.plant_log import PLANT_LOG_COLUMNS
from plant.physics.world import World

COL = {name: i for i, name in enumerate(PLANT_LOG_COLUMNS)}
M_P = 0.08
R_P = (0.1237, 0.1237, 0.0)  # front-right arm tip (flight test 2)


def _omega(row) -> np.ndarray:
    return np.array([row[COL["true_p_rad_s"]], row[COL["true_q_rad_s"]],
                     row[COL["true_r_rad_s"]]])


def test_payload_moves_the_centre_of_mass_as_computed(make_sim):
    # GIVEN 80 g attached at (0.1237, 0.1237, 0) m at mission time 0 WHEN the first armed
    # tick runs THEN the centre of mass PyBullet integrates (its base position) sits at
    # m_p r / (m + m_p) from the airframe's origin (the centre of its collision box, which
    # stays where the body is)
    import pybullet as pb

    sim = make_sim(PlantSetup(events=(AttachPayload(0, M_P, R_P),)))
    u = sim.setup.vehicle.hover_command(M_P)
    sim.advance(actuator(sim.t_us, (u,) * 4))
    c_expected = np.array(R_P) * M_P / (0.8 + M_P)
    assert np.allclose(sim.mass_properties.com_B_m, c_expected, atol=1e-15)
    w = sim.world
    lo, hi = pb.getAABB(w.body, -1, physicsClientId=w.client)
    box_centre_N = frames.ned_from_enu(tuple(0.5 * (a + b) for a, b in zip(lo, hi)))
    com_N = frames.ned_from_enu(pb.getBasePositionAndOrientation(
        w.body, physicsClientId=w.client)[0])
    s = sim.state
    assert np.allclose(box_centre_N, s.p_N_m, atol=1e-6)  # AABB margin aside, exact
    c_B = frames.rotate_inv(s.q_NB, tuple(np.subtract(com_N, box_centre_N)))
    assert np.allclose(c_B, c_expected, atol=1e-6)
    assert abs(c_expected[0] - 0.01125) < 1e-4  # the 11 mm of paper_errata item 7
    assert sim.payload_kg == M_P


def test_payload_at_hover_produces_the_gravity_torque_m_g_r(make_sim):
    # GIVEN hover of the loaded vehicle (thrust = total weight) WHEN the payload attaches
    # THEN the angular acceleration times the loaded inertia about the new CoM is the
    # payload's gravity torque (m g y, −m g x, 0) within 2 %
    sim = make_sim(PlantSetup(events=(AttachPayload(0, M_P, R_P),)))
    v = sim.setup.vehicle
    w_h = v.hover_rotor_speed_rad_s(M_P)
    sim.rotors.set_speeds((w_h,) * 4)
    u = v.hover_command(M_P)
    sim.advance(actuator(sim.t_us, (u,) * 4))
    alpha = np.array(sim.state.omega_B_rad_s) / sim.dt_s
    tau = np.array(sim.mass_properties.inertia_B_kg_m2) @ alpha
    mg = M_P * v.gravity_m_s2
    expected = np.array((mg * R_P[1], -mg * R_P[0], 0.0))
    assert np.allclose(tau[:2], expected[:2], rtol=0.02)
    assert abs(tau[2]) < 0.02 * abs(expected[0])
    assert expected[0] == pytest.approx(0.097, abs=0.001)  # paper_errata item 7


def test_payload_adds_products_of_inertia_to_the_body():
    # GIVEN the loaded mass properties (J_xy ≈ −1.1e-3 kg m²) in PyBullet, no gravity WHEN a
    # pure roll torque is applied THEN the body accelerates as J⁻¹ τ, pitch included: the
    # payload is a real inertia change, not an injected torque
    mp = add_point_mass(vehicle_mass_properties(VehicleParams()), M_P, R_P)
    j = np.array(mp.inertia_B_kg_m2)
    assert j[0, 1] == pytest.approx(-M_P * 0.8 / 0.88 * R_P[0] * R_P[1], rel=1e-12)
    world = World(dt_s=1e-3, gravity_m_s2=0.0)
    try:
        world.add_vehicle(mp, (0.15, 0.15, 0.04),
                          BodyState((0, 0, -10.0), (1.0, 0, 0, 0), (0, 0, 0), (0, 0, 0)))
        state = world.read()
        world.apply_wrench((0.0, 0.0, 0.0), (0.05, 0.0, 0.0), state)
        world.step()
        alpha = np.array(world.read().omega_B_rad_s) / 1e-3
    finally:
        world.close()
    expected = np.linalg.solve(j, (0.05, 0.0, 0.0))
    assert expected[1] > 0.1 * expected[0]  # the product couples roll into pitch
    assert np.allclose(alpha, expected, rtol=1e-6, atol=1e-5)


def test_attaching_keeps_the_motion_of_the_body(make_sim):
    # GIVEN a vehicle in motion WHEN a payload attaches (the base is rebuilt) THEN the body
    # origin's pose, velocity and rates are the same just before and after
    sim = make_sim(PlantSetup())
    w = sim.world
    moving = BodyState((1.0, 2.0, -3.0), frames.quat_from_euler_zyx(0.1, -0.2, 0.3),
                       (0.5, -0.3, 0.2), (0.4, -0.2, 0.1))
    w.reset(moving)
    w.set_mass_properties(add_point_mass(w.mass, M_P, R_P))
    after = w.read()
    for a, b in zip(after, moving):
        assert np.allclose(a, b, atol=1e-12)


def test_detach_restores_the_vehicle(make_sim):
    # GIVEN a payload attached at 0.2 s and dropped at 0.5 s WHEN flown THEN payload_kg is
    # 0.08 exactly on the ticks of [0.2, 0.5) s and the mass properties return to the
    # vehicle's own
    events = (AttachPayload(200_000, M_P, R_P), DetachPayload(500_000))
    sim = make_sim(PlantSetup(events=events))
    u = sim.setup.vehicle.hover_command()
    fly(sim, (0.0,) * 4, 7, armed=False)  # disarmed ticks before flight start do not count
    rows = fly(sim, (u,) * 4, 700)
    t0 = rows[0][0]
    loaded = [r[0] - t0 for r in rows if r[COL["payload_kg"]] > 0]
    assert loaded[0] == 200_000 and loaded[-1] == 499_000 and len(loaded) == 300
    assert sim.mass_properties == vehicle_mass_properties(sim.setup.vehicle)


def test_disturbance_torque_acts_for_its_duration(make_sim):
    # GIVEN hover WHEN a 0.02 N m roll torque acts for 0.1 s THEN it is applied on exactly
    # 100 ticks and the roll rate grows by τ T / J_xx (1 %)
    sim = make_sim(PlantSetup(events=(Disturbance(100_000, (0.02, 0.0, 0.0), 100_000),)))
    u = sim.setup.vehicle.hover_command()
    rows = fly(sim, (u,) * 4, 300)
    active = [r for r in rows if r[COL["dist_tx_N_m"]] != 0.0]
    assert len(active) == 100 and active[0][0] - rows[0][0] == 100_000
    p_after = rows[-1][COL["true_p_rad_s"]]
    assert p_after == pytest.approx(0.02 * 0.1 / 6.5e-3, rel=0.01)


def test_motor_efficiency_loss_on_the_front_right_motor(make_sim):
    # GIVEN hover with the paper geometry WHEN the front-right motor (2) drops to 50 %
    # THEN the vehicle rolls right (+p) and pitches nose down (−q)
    sim = make_sim(PlantSetup(events=(MotorEfficiency(0, 2, 0.5),)))
    assert sim.geometry.rotor_positions_B_m[1][:2] == (0.1237, 0.1237)
    u = sim.setup.vehicle.hover_command()
    rows = fly(sim, (u,) * 4, 50)
    w = _omega(rows[-1])
    assert w[0] > 0.5 and w[1] < -0.5


def test_events_are_checked():
    # GIVEN bad events WHEN built THEN each error names the event and the value
    with pytest.raises(PlantEventError, match="mass_kg = -1"):
        AttachPayload(0, -1.0, R_P)
    with pytest.raises(PlantEventError, match="motor = 7"):
        MotorEfficiency(0, 7, 0.5)
    with pytest.raises(PlantEventError, match="duration_us = 0"):
        Disturbance(0, (0.0, 0.0, 0.0), 0)
    with pytest.raises(SetupError, match="no payload is attached"):
        PlantSetup(events=(DetachPayload(0),))


def _run(seed: int, ticks: int = 1500) -> tuple[list, list]:
    events = (AttachPayload(300_000, M_P, R_P), Disturbance(500_000, (0.0, 0.01, 0.0), 200_000),
              MotorEfficiency(800_000, 3, 0.9), DetachPayload(1_200_000))
    from plant.physics.simulator import Simulator

    rows, sent = [], []
    with Simulator(PlantSetup(events=events, seed=seed, start="ground")) as sim:
        base = sim.setup.vehicle.hover_command()
        for k in range(ticks):
            sent.append(sim.frames())
            # a deterministic, varying command (what a controller would answer)
            u = tuple(base * (1.1 + 0.05 * np.sin(0.01 * k + i)) for i in range(4))
            sim.advance(actuator(sim.t_us, u))
            rows.append(sim.truth_row())
    return rows, sent


def test_same_setup_and_seed_give_bit_identical_runs():
    # GIVEN one setup and seed with every kind of event WHEN run twice THEN the ground-truth
    # rows and every outgoing frame are identical, bit for bit
    rows_a, sent_a = _run(seed=7)
    rows_b, sent_b = _run(seed=7)
    assert rows_a == rows_b
    assert sent_a == sent_b
    assert len({r[COL["payload_kg"]] for r in rows_a}) == 2  # the events did happen


def test_the_seed_changes_the_sensors_only(make_sim):
    # GIVEN two seeds WHEN run open loop THEN the sensor noise differs, the truth does not
    rows_a, sent_a = _run(seed=1, ticks=300)
    rows_b, sent_b = _run(seed=2, ticks=300)
    assert rows_a == rows_b
    assert sent_a[10][0].gyro_B_rad_s != sent_b[10][0].gyro_B_rad_s


def test_mass_properties_arithmetic_is_the_parallel_axis_theorem():
    # GIVEN a point mass added then a second one WHEN combined THEN the totals equal one
    # direct computation about the final centre of mass
    base = MassProperties(1.0, (0.0, 0.0, 0.0), ((0.01, 0, 0), (0, 0.02, 0), (0, 0, 0.03)))
    two = add_point_mass(add_point_mass(base, 0.1, (0.1, 0.0, 0.0)), 0.2, (0.0, -0.1, 0.05))
    pts = [(1.0, np.zeros(3)), (0.1, np.array([0.1, 0, 0])), (0.2, np.array([0, -0.1, 0.05]))]
    m = sum(p[0] for p in pts)
    c = sum(p[0] * p[1] for p in pts) / m
    j = np.diag([0.01, 0.02, 0.03]) + sum(
        mi * (np.dot(r - c, r - c) * np.eye(3) - np.outer(r - c, r - c)) for mi, r in pts
    )
    assert two.mass_kg == pytest.approx(m)
    assert np.allclose(two.com_B_m, c, atol=1e-15)
    assert np.allclose(two.inertia_B_kg_m2, j, atol=1e-15)
