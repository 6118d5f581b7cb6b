"""The one place that knows PyBullet's conventions, and the rotation helpers of the plant.

Conventions (DESIGN §4):

* Ours: inertial frame N = NED, body frame B = FRD, quaternions Hamilton scalar-first
  ``(w, x, y, z)``; ``q_NB`` rotates body vectors into NED: v_N = R(q_NB) v_B.
* PyBullet: world W is z-up, chosen here as ENU (x east, y north, z up); the link frame L of
  the vehicle is FLU (x forward, y left, z up); quaternions are ``(x, y, z, w)``.

So v_W = (v_E, v_N, −v_D) and v_L = (v_x, −v_y, −v_z). Both maps are their own inverse.
The attitude follows from q_WL = q_WN ⊗ q_NB ⊗ q_BL with q_WN = (0, 1/√2, 1/√2, 0) (π about
the north-east bisector) and q_BL = (0, 1, 0, 0) (π about x), which works out to
q_NB = (w + z, x + y, x − y, w − z)/√2 for q_WL = (w, x, y, z) (and the same map back).

PyBullet reports and resets the pose of the base's *inertial* frame P (centre of mass,
principal axes), not of the link frame. ``InertialOffset`` carries where P sits in the body
so that the state of the body origin (the unloaded centre of mass, where the IMU is) can be
recovered; see ``body_state_from_pybullet`` and ``pybullet_from_body_state``.

All functions take and return plain float tuples: they run every tick.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from hil_bridge.records import record_factory

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

_S = math.sqrt(0.5)


# -- vectors ---------------------------------------------------------------------------------
def enu_from_ned(v: Vec3) -> Vec3:
    """NED (north, east, down) -> PyBullet world ENU (east, north, up)."""
    return (v[1], v[0], -v[2])


def ned_from_enu(v: Vec3) -> Vec3:
    """PyBullet world ENU -> NED."""
    return (v[1], v[0], -v[2])


def flu_from_frd(v: Vec3) -> Vec3:
    """Body FRD -> PyBullet link FLU."""
    return (v[0], -v[1], -v[2])


def frd_from_flu(v: Vec3) -> Vec3:
    """PyBullet link FLU -> body FRD."""
    return (v[0], -v[1], -v[2])


# -- attitude --------------------------------------------------------------------------------
def q_NB_from_pybullet(q_WL_xyzw: Quat) -> Quat:
    """PyBullet link orientation (x, y, z, w), FLU in ENU -> q_NB (w, x, y, z), FRD in NED."""
    x, y, z, w = q_WL_xyzw
    return (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))


def pybullet_from_q_NB(q_NB: Quat) -> Quat:
    """q_NB (w, x, y, z) -> PyBullet link orientation (x, y, z, w)."""
    w, x, y, z = q_NB
    return (_S * (x + y), _S * (x - y), _S * (w - z), _S * (w + z))


def inertia_flu_from_frd(j_B: Mat3) -> Mat3:
    """Inertia tensor in FRD -> FLU: C J C with C = diag(1, −1, −1)."""
    (a, b, c), (_, d, e), (_, _, f) = j_B
    return ((a, -b, -c), (-b, d, e), (-c, e, f))


# -- quaternion and rotation helpers (Hamilton, scalar first) --------------------------------
def quat_mul(p: Quat, q: Quat) -> Quat:
    """p ⊗ q (paper eq. 2)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def quat_conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def dcm(q: Quat) -> Mat3:
    """R(q) of paper eq. (1), rows; v_N = R(q_NB) v_B."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)),
        (2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)),
        (2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)),
    )


def quat_from_dcm(r: Mat3) -> Quat:
    """Unit quaternion (w >= 0) of a proper rotation matrix (Shepperd's method)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    n = math.sqrt(sum(c * c for c in q))
    sign = 1.0 if q[0] >= 0.0 else -1.0
    return (sign * q[0] / n, sign * q[1] / n, sign * q[2] / n, sign * q[3] / n)


def rotate(q: Quat, v: Vec3) -> Vec3:
    """R(q) v (body -> NED for q = q_NB)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (q_v × v); v' = v + w t + q_v × t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_inv(q: Quat, v: Vec3) -> Vec3:
    """R(q)ᵀ v (NED -> body for q = q_NB): ``rotate`` with the conjugate, written out."""
    w, x, y, z = q[0], -q[1], -q[2], -q[3]
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def enu_rotated(q: Quat, a: Vec3, b: Vec3) -> tuple[Vec3, Vec3]:
    """R(q) a and R(q) b (body -> NED for q = q_NB), both in PyBullet's world ENU:
    ``enu_from_ned(rotate(q, ·))`` of two vectors in one call (a wrench, every step)."""
    w, x, y, z = q
    vx, vy, vz = a
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    a_W = (vy + w * ty + (z * tx - x * tz), vx + w * tx + (y * tz - z * ty),
           -(vz + w * tz + (x * ty - y * tx)))
    vx, vy, vz = b
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    b_W = (vy + w * ty + (z * tx - x * tz), vx + w * tx + (y * tz - z * ty),
           -(vz + w * tz + (x * ty - y * tx)))
    return a_W, b_W


def quat_from_euler_zyx(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Quat:
    """q_NB of ZYX Euler angles (yaw, then pitch, then roll)."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


# -- the inertial frame of the PyBullet base -------------------------------------------------
class InertialOffset(NamedTuple):
    """Where PyBullet's base inertial frame P sits in the body.

    com_B_m : centre of mass from the body origin, FRD [m].
    q_BP : orientation of the principal axes P in the body (w, x, y, z).
    """

    com_B_m: Vec3
    q_BP: Quat

    @property
    def is_identity(self) -> bool:
        return self.com_B_m == (0.0, 0.0, 0.0) and self.q_BP == (1.0, 0.0, 0.0, 0.0)


NO_OFFSET = InertialOffset((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))


def _q_LP(q_BP: Quat) -> Quat:
    """Principal axes as PyBullet's inertial frame, in FLU: C R_BP C with C = diag(1, -1, -1)
    (the same principal moments; identity stays identity)."""
    return (q_BP[0], q_BP[1], -q_BP[2], -q_BP[3])


def pybullet_inertial_frame(offset: InertialOffset) -> tuple[Vec3, Quat]:
    """``baseInertialFramePosition`` (FLU) and ``baseInertialFrameOrientation`` (x, y, z, w)."""
    w, x, y, z = _q_LP(offset.q_BP)
    return flu_from_frd(offset.com_B_m), (x, y, z, w)


class BodyState(NamedTuple):
    """State of the body origin: p_N_m, q_NB, v_N_m_s (NED), omega_B_rad_s (FRD)."""

    p_N_m: Vec3
    q_NB: Quat
    v_N_m_s: Vec3
    omega_B_rad_s: Vec3


_new_body_state = record_factory(BodyState)  # every physics step


def body_state_from_pybullet(
    pos_W: Vec3, orn_WP_xyzw: Quat, lin_W: Vec3, ang_W: Vec3, offset: InertialOffset
) -> BodyState:
    """PyBullet base state (inertial frame P, ENU) -> state of the body origin (NED/FRD)."""
    if offset is NO_OFFSET or offset.is_identity:
        x, y, z, w = orn_WP_xyzw  # q_NB_from_pybullet, written out (every step)
        q_NB = (_S * (w + z), _S * (x + y), _S * (x - y), _S * (w - z))
        p_N = (pos_W[1], pos_W[0], -pos_W[2])
        v_N = (lin_W[1], lin_W[0], -lin_W[2])
        w_N = (ang_W[1], ang_W[0], -ang_W[2])
        return _new_body_state((p_N, q_NB, v_N, rotate_inv(q_NB, w_N)))
    x, y, z, w = orn_WP_xyzw
    lw, lx, ly, lz = _q_LP(offset.q_BP)
    q_WL = quat_mul((w, x, y, z), (lw, -lx, -ly, -lz))  # q_WP ⊗ q_PL
    q_NB = q_NB_from_pybullet((q_WL[1], q_WL[2], q_WL[3], q_WL[0]))
    c_N = rotate(q_NB, offset.com_B_m)
    w_N = (ang_W[1], ang_W[0], -ang_W[2])
    p_N = (pos_W[1] - c_N[0], pos_W[0] - c_N[1], -pos_W[2] - c_N[2])
    # v_origin = v_com + ω × (p_origin − p_com) = v_com − ω × c_N
    cx = w_N[1] * c_N[2] - w_N[2] * c_N[1]
    cy = w_N[2] * c_N[0] - w_N[0] * c_N[2]
    cz = w_N[0] * c_N[1] - w_N[1] * c_N[0]
    v_N = (lin_W[1] - cx, lin_W[0] - cy, -lin_W[2] - cz)
    return BodyState(p_N, q_NB, v_N, rotate_inv(q_NB, w_N))


def pybullet_from_body_state(
    state: BodyState, offset: InertialOffset
) -> tuple[Vec3, Quat, Vec3, Vec3]:
    """State of the body origin -> PyBullet base (pos, orn xyzw, linear, angular), all ENU."""
    p_N, q_NB, v_N, omega_B = state
    c_N = rotate(q_NB, offset.com_B_m)
    w_N = rotate(q_NB, omega_B)
    p_com = (p_N[0] + c_N[0], p_N[1] + c_N[1], p_N[2] + c_N[2])
    v_com = (
        v_N[0] + w_N[1] * c_N[2] - w_N[2] * c_N[1],
        v_N[1] + w_N[2] * c_N[0] - w_N[0] * c_N[2],
        v_N[2] + w_N[0] * c_N[1] - w_N[1] * c_N[0],
    )
    x, y, z, w = pybullet_from_q_NB(q_NB)
    q_WP = quat_mul((w, x, y, z), _q_LP(offset.q_BP))  # q_WL ⊗ q_LP
    return (
        enu_from_ned(p_com),
        (q_WP[1], q_WP[2], q_WP[3], q_WP[0]),
        enu_from_ned(v_com),
        enu_from_ned(w_N),
    )
