"""The PyBullet world: a ground plane and the vehicle as one rigid base body.

Owns the ``physicsClientId`` (every call passes it: no global engine state) and speaks only
NED/FRD to the rest of the plant; ``plant.model.frames`` does every conversion.

Facts about PyBullet 3.2 (Bullet's ``btMultiBody``) this module relies on, each checked by a
test in ``tests/plant``:

* ``getBasePositionAndOrientation`` / ``resetBasePositionAndOrientation`` address the base's
  *inertial* frame (centre of mass, principal axes), not the link frame; ``getBaseVelocity``
  is the velocity of the centre of mass. ``frames.body_state_from_pybullet`` recovers the
  body origin.
* External forces and torques are cleared after every ``stepSimulation``: ``apply_wrench``
  must be called before each physics step. They are applied in WORLD_FRAME at the current
  centre of mass (for the base, LINK_FRAME would use the inertial frame's axes, which
  differ from the body's once a payload adds products of inertia).
* Default linear and angular damping are 0.04 (a 10 rad/s spin loses 30 % in 1 s): set to 0.
* Base velocities are clamped to ``maxJointVelocity`` (default 100 m/s and 100 rad/s): raised
  to ``MAX_BASE_VELOCITY``.
* The base integration includes the gyroscopic term ω × Jω, but explicitly (forward Euler
  on ω, then the pose with the new ω). At 1 kHz a 10 rad/s torque-free tumble near the
  intermediate axis (J = diag(5, 7, 11)e-3 kg m²) then drifts 1.6 % in angular momentum over
  10 s and its attitude leaves an RK4 solution by 1.7° within 2 s. ``apply_wrench``
  therefore adds the correction torque ω×Jω − ω_m×Jω_m with the Heun midpoint
  ω_m = ω + ½ Δt J⁻¹(τ − ω×Jω): PyBullet's explicit gyroscopic term is replaced by a
  second-order one (0.11° over 2 s, 0.20 % over 10 s; tests/plant/test_plant_rigid_body).
* A payload changes mass, centre of mass and the inertia tensor (with products): the base
  cannot move its inertial frame in place (``changeDynamics`` sets only mass and the
  diagonal), so ``set_mass_properties`` rebuilds the base with the new inertial frame and
  restores the exact state of the body origin (pose, velocity, rate).
"""

from __future__ import annotations

import os
import sys

import pybullet as pb

from plant.model import frames
from plant.model.frames import BodyState, Vec3
from plant.model.payload import MassProperties, principal_axes

MAX_BASE_VELOCITY = 1.0e4  # m/s and rad/s: no clamp in practice
_WORLD_FRAME = pb.WORLD_FRAME


class WorldError(RuntimeError):
    """The physics engine could not be started or used."""


class World:
    """PyBullet world with a ground plane (z = 0, NED down = 0) and one vehicle body.

    dt_s : physics step [s] (``setTimeStep``).
    gravity_m_s2 : g, along +down.
    gui : open the PyBullet GUI instead of DIRECT (needs a display).
    gyroscopic_correction : replace PyBullet's explicit gyroscopic term by the second-order
        one (module docstring); off only to show what PyBullet alone does.
    """

    def __init__(self, *, dt_s: float, gravity_m_s2: float, gui: bool = False,
                 gyroscopic_correction: bool = True):
        self.dt_s = dt_s
        self.gyroscopic_correction = gyroscopic_correction
        self.gravity_m_s2 = gravity_m_s2
        self.gui = gui
        if gui and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            # PyBullet's GUI would end the whole process ("cannot connect to X server")
            raise WorldError("--gui needs a display: DISPLAY is not set (run without --gui)")
        client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if client < 0:
            raise WorldError(
                "PyBullet could not connect in "
                + ("GUI mode (is there a display? try without --gui)" if gui else "DIRECT mode")
            )
        self.client = client
        c = client
        pb.setGravity(*frames.enu_from_ned((0.0, 0.0, gravity_m_s2)), physicsClientId=c)
        pb.setTimeStep(dt_s, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=c
        )
        if gui:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        plane_visual = (
            pb.createVisualShape(pb.GEOM_PLANE, rgbaColor=(0.6, 0.65, 0.6, 1.0), physicsClientId=c)
            if gui
            else -1
        )
        self.ground = pb.createMultiBody(0.0, plane, plane_visual, physicsClientId=c)
        self.body = -1
        self._collision = -1
        self._visual = -1
        self._half_extents: Vec3 = (0.0, 0.0, 0.0)
        self._offset = frames.NO_OFFSET
        self._pos_W: Vec3 = (0.0, 0.0, 0.0)
        self._j: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        self._jinv: tuple[float, ...] = self._j
        self.mass = MassProperties(1.0, (0.0, 0.0, 0.0), ((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0)))

    # -- vehicle ---------------------------------------------------------------------------
    def add_vehicle(
        self, mass: MassProperties, half_extents_m: Vec3, state: BodyState,
        rotor_positions_B_m: tuple[Vec3, ...] = (),
    ) -> None:
        """Create the vehicle body (collision box ``half_extents_m``) in ``state``."""
        if self.body >= 0:
            raise WorldError("the world already has a vehicle")
        c = self.client
        self._half_extents = half_extents_m
        self._collision = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=half_extents_m, physicsClientId=c  # a box is symmetric
        )
        if self.gui:
            self._visual = self._make_visual(half_extents_m, rotor_positions_B_m)
        self._build(mass, state)

    def set_mass_properties(self, mass: MassProperties) -> None:
        """Rebuild the body with new mass properties, keeping the body origin's exact state."""
        state = self.read()
        pb.removeBody(self.body, physicsClientId=self.client)
        self.body = -1
        self._build(mass, state)

    def _build(self, mass: MassProperties, state: BodyState) -> None:
        c = self.client
        moments, offset = principal_axes(mass)
        pos_L, orn_LP = frames.pybullet_inertial_frame(offset)
        pos, orn, lin, ang = frames.pybullet_from_body_state(state, offset)
        self.body = pb.createMultiBody(
            baseMass=mass.mass_kg,
            baseCollisionShapeIndex=self._collision,
            baseVisualShapeIndex=self._visual,
            basePosition=pos,  # the inertial-frame pose is set right below
            baseOrientation=orn,
            baseInertialFramePosition=pos_L,
            baseInertialFrameOrientation=orn_LP,
            physicsClientId=c,
        )
        pb.changeDynamics(
            self.body, -1, localInertiaDiagonal=moments, linearDamping=0.0,
            angularDamping=0.0, maxJointVelocity=MAX_BASE_VELOCITY, physicsClientId=c,
        )
        pb.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=c)
        pb.resetBaseVelocity(self.body, lin, ang, physicsClientId=c)
        # the shared NO_OFFSET when there is none (frames takes the short path on it)
        self._offset = frames.NO_OFFSET if offset.is_identity else offset
        self.mass = mass
        j = mass.inertia_B_kg_m2
        self._j = (*j[0], *j[1], *j[2])
        self._jinv = _inverse3(self._j)
        self._pos_W = pos

    def _make_visual(self, half: Vec3, rotors: tuple[Vec3, ...]) -> int:
        c = self.client
        shapes = [pb.GEOM_BOX] + [pb.GEOM_CYLINDER] * len(rotors)
        extents = [(half[0] * 0.35, half[1] * 0.35, half[2] * 0.5)]
        extents += [(0.0, 0.0, 0.0)] * len(rotors)
        radii = [0.0] + [0.06] * len(rotors)
        lengths = [0.0] + [0.01] * len(rotors)
        positions = [(0.0, 0.0, 0.0)] + [frames.flu_from_frd(r) for r in rotors]
        colours = [(0.2, 0.2, 0.25, 1.0)] + [
            (0.9, 0.2, 0.2, 0.8) if r[0] > 0 else (0.2, 0.2, 0.9, 0.8) for r in rotors
        ]
        return pb.createVisualShapeArray(
            shapeTypes=shapes, halfExtents=extents, radii=radii, lengths=lengths,
            visualFramePositions=positions, rgbaColors=colours, physicsClientId=c,
        )

    # -- per step --------------------------------------------------------------------------
    def read(self) -> BodyState:
        """State of the body origin: NED position and velocity, q_NB, FRD body rates."""
        c = self.client
        pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=c)
        self._pos_W = pos
        return frames.body_state_from_pybullet(pos, orn, lin, ang, self._offset)

    def reset(self, state: BodyState) -> None:
        """Put the body origin into ``state`` (pose, velocity, rate)."""
        pos, orn, lin, ang = frames.pybullet_from_body_state(state, self._offset)
        pb.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=self.client)
        pb.resetBaseVelocity(self.body, lin, ang, physicsClientId=self.client)
        self._pos_W = pos

    def apply_wrench(self, force_B_N: Vec3, torque_B_N_m: Vec3, state: BodyState) -> None:
        """Apply a body-frame force at the centre of mass and a torque about it for the next
        step, with the gyroscopic correction (module docstring) computed from ``state``."""
        tx, ty, tz = torque_B_N_m
        if self.gyroscopic_correction:
            tx, ty, tz = self._corrected(tx, ty, tz, state.omega_B_rad_s)
        force_W, torque_W = frames.enu_rotated(state.q_NB, force_B_N, (tx, ty, tz))
        c = self.client
        pb.applyExternalForce(self.body, -1, force_W, self._pos_W, _WORLD_FRAME,
                              physicsClientId=c)
        pb.applyExternalTorque(self.body, -1, torque_W, _WORLD_FRAME, physicsClientId=c)

    def _corrected(self, tx: float, ty: float, tz: float, omega_B: Vec3) -> Vec3:
        """τ + ω×Jω − ω_m×Jω_m, ω_m = ω + ½Δt J⁻¹(τ − ω×Jω) (body frame, about the CoM)."""
        wx, wy, wz = omega_B
        j = self._j
        ji = self._jinv
        # g0 = ω × Jω
        hx = j[0] * wx + j[1] * wy + j[2] * wz
        hy = j[3] * wx + j[4] * wy + j[5] * wz
        hz = j[6] * wx + j[7] * wy + j[8] * wz
        g0x = wy * hz - wz * hy
        g0y = wz * hx - wx * hz
        g0z = wx * hy - wy * hx
        # ω_m = ω + ½Δt J⁻¹(τ − g0)
        ax, ay, az = tx - g0x, ty - g0y, tz - g0z
        h = 0.5 * self.dt_s
        mx = wx + h * (ji[0] * ax + ji[1] * ay + ji[2] * az)
        my = wy + h * (ji[3] * ax + ji[4] * ay + ji[5] * az)
        mz = wz + h * (ji[6] * ax + ji[7] * ay + ji[8] * az)
        hx = j[0] * mx + j[1] * my + j[2] * mz
        hy = j[3] * mx + j[4] * my + j[5] * mz
        hz = j[6] * mx + j[7] * my + j[8] * mz
        return (
            tx + g0x - (my * hz - mz * hy),
            ty + g0y - (mz * hx - mx * hz),
            tz + g0z - (mx * hy - my * hx),
        )

    def step(self) -> None:
        pb.stepSimulation(physicsClientId=self.client)

    def follow_camera(self, p_N_m: Vec3) -> None:
        """GUI only: keep the camera on the vehicle."""
        if self.gui:
            pb.resetDebugVisualizerCamera(
                1.6, 45.0, -25.0, frames.enu_from_ned(p_N_m), physicsClientId=self.client
            )

    def close(self) -> None:
        if self.client >= 0:
            try:
                pb.disconnect(physicsClientId=self.client)
            finally:
                self.client = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _inverse3(m: tuple[float, ...]) -> tuple[float, ...]:
    a, b, c, d, e, f, g, h, i = m
    co00 = e * i - f * h
    co01 = -(d * i - f * g)
    co02 = d * h - e * g
    det = a * co00 + b * co01 + c * co02
    if det == 0.0:
        raise WorldError("singular inertia tensor")
    inv = 1.0 / det
    return (
        co00 * inv, -(b * i - c * h) * inv, (b * f - c * e) * inv,
        co01 * inv, (a * i - c * g) * inv, -(a * f - c * d) * inv,
        co02 * inv, -(a * h - b * g) * inv, (a * e - b * d) * inv,
    )

