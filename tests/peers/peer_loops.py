"""Small closed loops for the peer laws, without PyBullet.

* ``fly_rigid``: the rigid body J = J_D under exact torque (no motors), the law held over each
  tick (zero-order hold, as a digital controller), the quaternion's sign flipped every tick
  (the same rotation, the other representation: a law that unwinds or depends on the sign
  shows it). Euler's equation (10) by the midpoint rule over the tick, the attitude by the
  exact exponential of the mean rate.
* ``fly_step``: the same body behind the controller's real actuator chain: prioritized
  allocation (13), (22) (``controller.law.allocation``), the ESC map, a first-order lag of
  T_M = 50 ms on rotor speed (11), thrust c_f ω² (12), the wrench through M (13); the
  reference q_r steps at t = 0 and the trajectory generator (20) makes the command. The
  collective stays at the weight (no translation is simulated). The thrust of a tick is that
  of the rotor speed at its start (as the PyBullet plant applies it).

The 8 attitudes of the convergence grid are those of tests/controller/test_ctl_baseline.py
(PX4's AttitudeControlConvergenceTest idea, with 179° cases on every axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.law import quat
from controller.law.allocation import Allocator, EscMap
from controller.law.params import DesignParams, rotor_geometry
from controller.law.trajectory import TrajectoryGenerator

DESIGN = DesignParams()
GEOMETRY = rotor_geometry("paper", DESIGN.arm_length_m)
J = DESIGN.inertia_kg_m2
ZERO = (0.0, 0.0, 0.0)


def grid_attitudes() -> list[quat.Quat]:
    rad = math.radians
    return [
        quat.IDENTITY,
        quat.from_axis_angle((1, 0, 0), rad(179.0)),
        quat.from_axis_angle((0, 1, 0), rad(-179.0)),
        quat.from_axis_angle((0, 0, 1), rad(179.0)),
        quat.from_axis_angle((1, 1, 1), rad(120.0)),
        quat.from_euler_zyx(rad(30), rad(-60), rad(100)),
        quat.from_euler_zyx(rad(-150), rad(20), rad(-45)),
        quat.from_axis_angle((0.2, -0.7, 0.4), rad(90.0)),
    ]


def _rigid_step(q, w, tau, dt):
    """One tick of the rigid body J under a constant torque: midpoint rule on (10), exact
    exponential of the mean rate on (7)."""
    jx, jy, jz = J
    tx, ty, tz = tau

    def wdot(wx, wy, wz):
        return ((tx - (wy * jz * wz - wz * jy * wy)) / jx,
                (ty - (wz * jx * wx - wx * jz * wz)) / jy,
                (tz - (wx * jy * wy - wy * jx * wx)) / jz)

    wx, wy, wz = w
    a = wdot(wx, wy, wz)
    b = wdot(wx + 0.5 * dt * a[0], wy + 0.5 * dt * a[1], wz + 0.5 * dt * a[2])
    wn = (wx + dt * b[0], wy + dt * b[1], wz + dt * b[2])
    q = quat.integrate(q, (0.5 * (wx + wn[0]), 0.5 * (wy + wn[1]), 0.5 * (wz + wn[2])), dt)
    return q, wn


@dataclass
class RigidRun:
    d: np.ndarray  # angle to the goal after each tick [rad]
    tilt: np.ndarray  # angle between the body z axis and the goal's [rad]
    d0: float
    observed: np.ndarray  # ``observe(law, q)`` right after each torque call (or empty)


def _tilt_between(a: quat.Quat, b: quat.Quat) -> float:
    za = quat.rotate(a, (0.0, 0.0, 1.0))
    zb = quat.rotate(b, (0.0, 0.0, 1.0))
    c = za[0] * zb[0] + za[1] * zb[1] + za[2] * zb[2]
    return math.acos(max(-1.0, min(1.0, c)))


def fly_rigid(law, start: quat.Quat, goal: quat.Quat, dt: float, duration_s: float,
              observe=None) -> RigidRun:
    """Hold the command (goal, 0, 0) from rest at ``start``; sign of q flipped every tick.

    observe : optional ``f(law, q) -> float`` evaluated after each torque call (on the state
    the torque was computed for), e.g. a Lyapunov function from the law's errors.
    """
    law.reset()
    q, w = start, ZERO
    ds, tilts, obs = [], [], []
    for _ in range(round(duration_s / dt)):
        tau = law.torque(q, w, goal, ZERO, ZERO)
        if observe is not None:
            obs.append(observe(law, q))
        q, w = _rigid_step(q, w, tau, dt)
        q = (-q[0], -q[1], -q[2], -q[3])
        ds.append(quat.angle_between(goal, q))
        tilts.append(_tilt_between(goal, q))
    return RigidRun(np.array(ds), np.array(tilts), quat.angle_between(goal, start),
                    np.array(obs))


@dataclass
class StepRun:
    t_s: np.ndarray
    roll_deg: np.ndarray
    cmd_roll_deg: np.ndarray
    saturation: np.ndarray  # allocation flags per tick

    def overshoot_pct(self, step_deg: float) -> float:
        return max(0.0, (float(self.roll_deg.max()) / step_deg - 1.0) * 100.0)

    def rise_s(self, step_deg: float) -> float:
        """Time to 90 % of the step (inf if never)."""
        i = np.nonzero(self.roll_deg >= 0.9 * step_deg)[0]
        return float(self.t_s[i[0]]) if len(i) else math.inf


def fly_step(law, *, step_deg: float = 20.0, duration_s: float = 1.5, dt: float = 1e-3,
             motor_time_constant_s: float = 0.05, feedback: bool = True) -> StepRun:
    """A roll step of q_r at t = 0 from a level hover, through allocation and motor lag.

    feedback : hand the allocator's saturated torque to ``law.saturation_feedback`` when
    the law has one (PX4's anti-windup), as the flight core does.
    """
    d = DESIGN
    alloc = Allocator.from_design(d, GEOMETRY)
    esc = EscMap(d)
    gen = TrajectoryGenerator(22.0, 1.6, dt)  # ATT_W0, ATT_D defaults
    gen.reset(quat.IDENTITY)
    q_r = quat.from_euler_zyx(math.radians(step_deg), 0.0, 0.0)
    q, w = quat.IDENTITY, ZERO
    omega = [math.sqrt(d.weight_N / 4.0 / d.thrust_coefficient_N_s2)] * 4
    a = 1.0 - math.exp(-dt / motor_time_constant_s)
    cf = d.thrust_coefficient_N_s2
    law.reset()
    fb = getattr(law, "saturation_feedback", None) if feedback else None
    rolls, cmds, sats = [], [], []
    for _ in range(round(duration_s / dt)):
        q_c, w_c, wd_c = gen.step(q_r)
        tau = law.torque(q, w, q_c, w_c, wd_c)
        res = alloc.allocate(tau[0], tau[1], tau[2], d.weight_N)
        if fb is not None:
            fb(tau, res.tau_N_m)
        u = esc.command(esc.rotor_speed(res.thrust_N))
        target = [d.esc_offset_rad_s + d.esc_gain_rad_s * ui for ui in u]
        f = tuple(cf * o * o for o in omega)
        tx, ty, tz, _ = alloc.wrench(f)
        omega = [o + a * (t - o) for o, t in zip(omega, target)]
        q, w = _rigid_step(q, w, (tx, ty, tz), dt)
        rolls.append(math.degrees(quat.to_euler_zyx(q)[0]))
        cmds.append(math.degrees(quat.to_euler_zyx(q_c)[0]))
        sats.append(res.saturation)
    n = len(rolls)
    return StepRun((np.arange(n) + 1) * dt, np.array(rolls), np.array(cmds), np.array(sats))
