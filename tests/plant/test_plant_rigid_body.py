"""The rigid body PyBullet integrates, against Euler's equations (10) and the kinematics (7):
a torque-free tumble near the intermediate axis (Dzhanibekov) and angular momentum."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.model import frames
from plant.model.frames import BodyState
from plant.model.payload import MassProperties
from plant.physics.world import World

J = (5.0e-3, 7.0e-3, 1.1e-2)  # distinct moments: y is the intermediate axis
OMEGA0 = (0.3, 10.0, 0.3)  # rad/s, near the intermediate axis
DT = 1e-3


def _world(**kwargs) -> World:
    w = World(dt_s=DT, gravity_m_s2=0.0, **kwargs)
    mass = MassProperties(0.8, (0.0, 0.0, 0.0), ((J[0], 0, 0), (0, J[1], 0), (0, 0, J[2])))
    w.add_vehicle(mass, (0.15, 0.15, 0.04),
                  BodyState((0.0, 0.0, -100.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), OMEGA0))
    return w


def _tumble(world: World, seconds: float) -> list[BodyState]:
    states = []
    state = world.read()
    for _ in range(round(seconds / DT)):
        world.apply_wrench((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), state)
        world.step()
        state = world.read()
        states.append(state)
    return states


def _rk4_reference(seconds: float, substeps: int = 4) -> list[tuple]:
    """RK4 of J ω̇ = −ω × Jω (10) and q̇ = ½ q ⊗ (0, ω) (7), sampled every DT."""
    jx, jy, jz = J

    def f(s):
        w, x, y, z, p, q, r = s
        return (
            0.5 * (-x * p - y * q - z * r),
            0.5 * (w * p + y * r - z * q),
            0.5 * (w * q - x * r + z * p),
            0.5 * (w * r + x * q - y * p),
            (jy - jz) * q * r / jx,
            (jz - jx) * r * p / jy,
            (jx - jy) * p * q / jz,
        )

    s = (1.0, 0.0, 0.0, 0.0, *OMEGA0)
    h = DT / substeps
    out = []
    for _ in range(round(seconds / DT)):
        for _ in range(substeps):
            k1 = f(s)
            k2 = f(tuple(a + 0.5 * h * b for a, b in zip(s, k1)))
            k3 = f(tuple(a + 0.5 * h * b for a, b in zip(s, k2)))
            k4 = f(tuple(a + h * b for a, b in zip(s, k3)))
            s = tuple(a + h / 6.0 * (b + 2 * c + 2 * d + e)
                      for a, b, c, d, e in zip(s, k1, k2, k3, k4))
            n = math.sqrt(sum(c * c for c in s[:4]))
            s = (*(c / n for c in s[:4]), *s[4:])
        out.append(s)
    return out


def _angle_deg(p, q) -> float:
    return math.degrees(2.0 * math.acos(min(1.0, abs(float(np.dot(p, q))))))


def _momentum_N(state: BodyState) -> np.ndarray:
    w = state.omega_B_rad_s
    return np.array(frames.rotate(state.q_NB, (J[0] * w[0], J[1] * w[1], J[2] * w[2])))


def _tumbled(seconds: float, **world_kwargs) -> list[BodyState]:
    """``_tumble`` in a fresh ``_world`` (closed afterwards)."""
    world = _world(**world_kwargs)
    try:
        return _tumble(world, seconds)
    finally:
        world.close()


def _momentum_drift(states: list[BodyState]) -> float:
    """Largest |L(t) − L(0)| / |L(0)| of the NED angular momentum over ``states``."""
    l0 = _momentum_N(BodyState((0, 0, 0), (1.0, 0, 0, 0), (0, 0, 0), OMEGA0))
    return max(np.linalg.norm(_momentum_N(s) - l0) for s in states) / np.linalg.norm(l0)


def test_intermediate_axis_tumble_flips_and_matches_rk4():
    # GIVEN a torque-free body spinning near its intermediate axis WHEN PyBullet integrates
    # it for 2 s at 1 kHz THEN it flips (Dzhanibekov: ω_y reverses) and its attitude stays
    # within 0.5° of an independent RK4 integration of (10) and (7)
    states = _tumbled(2.0)
    ref = _rk4_reference(2.0)
    assert min(s.omega_B_rad_s[1] for s in states) < -0.9 * OMEGA0[1]
    assert min(r[5] for r in ref) < -0.9 * OMEGA0[1]
    err = max(_angle_deg(s.q_NB, r[:4]) for s, r in zip(states, ref))
    assert err < 0.5
    assert np.allclose(states[-1].omega_B_rad_s, ref[-1][4:], atol=0.05)


def test_angular_momentum_is_conserved_over_10_s():
    # GIVEN the same tumble WHEN integrated for 10 s THEN the world-frame angular momentum
    # J ω rotated into NED drifts by less than 1 %
    assert _momentum_drift(_tumbled(10.0)) < 0.01


def test_pybullet_alone_integrates_the_gyroscopic_term_only_to_first_order():
    # GIVEN the same tumble WHEN PyBullet integrates it without our correction THEN its
    # momentum drifts several times more than with it (why plant.physics.world corrects it)
    drifts = [
        _momentum_drift(_tumbled(10.0, gyroscopic_correction=False)),
        _momentum_drift(_tumbled(10.0)),
    ]
    assert drifts[0] > 3.0 * drifts[1]


def test_base_velocity_is_not_clamped_at_100():
    # GIVEN PyBullet's default clamp of base velocities at 100 WHEN the body is thrown at
    # 150 m/s and spun at 150 rad/s about its major axis THEN both are kept
    world = World(dt_s=DT, gravity_m_s2=0.0)
    try:
        mass = MassProperties(0.8, (0.0, 0.0, 0.0), ((J[0], 0, 0), (0, J[1], 0), (0, 0, J[2])))
        world.add_vehicle(mass, (0.15, 0.15, 0.04),
                          BodyState((0.0, 0.0, -100.0), (1.0, 0, 0, 0), (150.0, 0, 0),
                                    (0, 0, 150.0)))
        for _ in range(10):
            world.step()
        s = world.read()
    finally:
        world.close()
    assert s.v_N_m_s[0] == pytest.approx(150.0, rel=1e-9)
    assert s.omega_B_rad_s[2] == pytest.approx(150.0, rel=1e-9)
    assert s.p_N_m[0] == pytest.approx(1.5, rel=1e-9)


def test_gui_without_a_display_is_a_clear_error(monkeypatch):
    # GIVEN no display WHEN the GUI is asked for THEN a WorldError says so (PyBullet itself
    # would end the whole process)
    from plant.physics.world import WorldError

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(WorldError, match="needs a display"):
        World(dt_s=DT, gravity_m_s2=9.81, gui=True)
