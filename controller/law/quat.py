"""Quaternion and SO(3) math on plain floats (paper §II-A and the Appendix).

Hamilton convention, scalar first ``q = (w, x, y, z) = (q0, ε)``; a quaternion ``q_NB``
rotates vectors from the body frame (FRD) to the inertial frame (NED): ``v_N = q ⊗ v_B ⊗ q̄``.
PyBullet and scipy order ``(x, y, z, w)``; that conversion lives in ``plant/model/frames.py`` only.

Everything here takes and returns tuples of floats: on the 1 kHz path a tuple of floats is
about ten times cheaper than a numpy 3-vector (docs/contributing.md).

Paper equations: product (2), rotation matrix ρ(q) (1), vector rotation (3), the short-way
operator (·)⁺ (5), geodesic distance ‖q‖_SO(3) (6), kinematics (7), logarithm (44)–(46).

Note on scale (paper_errata.md note 4): ``log_v q = (α/2)·n`` is *half* the rotation angle
times the axis, so ``exp_v(log_v(q)) = q`` and the rotation vector is ``2·log_v(q⁺)``.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)

# Below this |ε| the logarithm uses the series (46) and the exponential its Taylor form.
# At |ε| = 1e-6 the first omitted terms are 1e-24 relative: far below double precision.
_SMALL = 1e-6


class QuaternionError(ValueError):
    """A quaternion that cannot be used (zero length, not finite)."""


# -- products and inverses ----------------------------------------------------------------
def mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a ⊗ b`` (paper eq. 2)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def conj(q: Quat) -> Quat:
    """Complex conjugate ``q̄ = (q0, -ε)``; the inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def norm(q: Quat) -> float:
    """Euclidean length |q| in R⁴."""
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def inverse(q: Quat) -> Quat:
    """``q⁻¹ = q̄ / |q|²`` (paper §II-A); raises QuaternionError for the zero quaternion."""
    n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    if not n2 > 0.0 or math.isinf(n2):
        raise QuaternionError(f"quaternion {q!r} has no inverse")
    return (q[0] / n2, -q[1] / n2, -q[2] / n2, -q[3] / n2)


def normalize(q: Quat) -> Quat:
    """``q / |q|``; raises QuaternionError for a zero or non-finite quaternion."""
    n = norm(q)
    if not n > 0.0 or math.isinf(n) or math.isnan(n):
        raise QuaternionError(f"quaternion {q!r} cannot be normalized")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def positive(q: Quat) -> Quat:
    """The short-way representative ``q⁺`` (paper eq. 5): ``q`` if q0 >= 0, else ``-q``."""
    if q[0] >= 0.0:
        return q
    return (-q[0], -q[1], -q[2], -q[3])


# -- rotations ----------------------------------------------------------------------------
def dcm(q: Quat) -> tuple[Vec3, Vec3, Vec3]:
    """Rotation matrix ρ(q) = I + 2q0[ε]× + 2[ε]×² (paper eq. 1), as three rows.

    For ``q_NB`` this is R_NB: ``v_N = R_NB v_B``.
    """
    w, x, y, z = q
    return (
        (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
        (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
        (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)),
    )


def rotate(q: Quat, v: Vec3) -> Vec3:
    """``Ad_q v``: the vector part of ``q ⊗ (0, v) ⊗ q̄`` (paper eq. 3) for a unit ``q``.

    Evaluated as ``v + 2 q0 (ε × v) + 2 ε × (ε × v)``, which equals ρ(q) v.
    """
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_inv(q: Quat, v: Vec3) -> Vec3:
    """``Ad_q̄ v = ρ(q)ᵀ v`` for a unit ``q`` (e.g. NED -> body for ``q_NB``)."""
    return rotate((q[0], -q[1], -q[2], -q[3]), v)


# -- logarithm and exponential ------------------------------------------------------------
def command_in_body(q: Quat, q_c: Quat, a_C: Vec3, b_C: Vec3) -> tuple[float, ...]:
    """The error quaternion (14) q_e = q̄_c ⊗ q (B -> C) and two command-frame vectors
    rotated into the body, R_BC v = ρ(q_e)ᵀ v = v − 2 e0 (ε × v) + 2 ε × (ε × v) (sign of
    q_e irrelevant): the flat tuple (e0, e1, e2, e3, (R_BC a)xyz, (R_BC b)xyz), for the control
    laws' ᶜω_C and ᶜω̇_C. Written out in floats: it runs every tick."""
    cw, cx, cy, cz = q_c
    qw, qx, qy, qz = q
    ew = cw * qw + cx * qx + cy * qy + cz * qz
    ex = cw * qx - cx * qw - cy * qz + cz * qy
    ey = cw * qy + cx * qz - cy * qw - cz * qx
    ez = cw * qz - cx * qy + cy * qx - cz * qw
    vx, vy, vz = a_C
    tx = 2.0 * (ey * vz - ez * vy)
    ty = 2.0 * (ez * vx - ex * vz)
    tz = 2.0 * (ex * vy - ey * vx)
    ax = vx - ew * tx + (ey * tz - ez * ty)
    ay = vy - ew * ty + (ez * tx - ex * tz)
    az = vz - ew * tz + (ex * ty - ey * tx)
    vx, vy, vz = b_C
    tx = 2.0 * (ey * vz - ez * vy)
    ty = 2.0 * (ez * vx - ex * vz)
    tz = 2.0 * (ex * vy - ey * vx)
    return (
        ew, ex, ey, ez, ax, ay, az,
        vx - ew * tx + (ey * tz - ez * ty),
        vy - ew * ty + (ez * tx - ex * tz),
        vz - ew * tz + (ex * ty - ey * tx),
    )


def log_v(q: Quat) -> Vec3:
    """``log_v q = atan2(|ε|, q0) ε/|ε|`` (paper eq. 44) = (α/2)·n, in R³.

    Exact to double precision over the whole sphere: atan2 is well conditioned everywhere
    (acos(q0) is not, near the identity); for |ε| < 1e-6 and q0 > 0 the arctan series (46)
    replaces the quotient, so the identity is no singularity. ``log_v(±q_id) = 0`` (§II-A).
    Pass ``positive(q)`` for the short-way logarithm.
    """
    w, x, y, z = q
    s2 = x * x + y * y + z * z
    s = math.sqrt(s2)
    if s < _SMALL:
        if s == 0.0:
            return (0.0, 0.0, 0.0)
        if w > 0.0:
            # (46): ε/q0 · [1 - |ε|²/(3 q0²) + ...]; the next term is below 1e-24
            f = (1.0 - s2 / (3.0 * w * w)) / w
            return (f * x, f * y, f * z)
    f = math.atan2(s, w) / s
    return (f * x, f * y, f * z)


def log(q: Quat) -> Quat:
    """Quaternion logarithm ``log q = (0, log_v q)`` (paper §II-A)."""
    v = log_v(q)
    return (0.0, v[0], v[1], v[2])


def exp_v(v: Vec3) -> Quat:
    """``exp((0, v)) = (cos|v|, sin|v| v/|v|)``: the inverse of ``log_v`` (|v| <= π/2 gives
    q0 >= 0). Series form for |v| < 1e-6."""
    vx, vy, vz = v
    a2 = vx * vx + vy * vy + vz * vz
    a = math.sqrt(a2)
    if a < _SMALL:
        c = 1.0 - 0.5 * a2
        f = 1.0 - a2 / 6.0
    else:
        c = math.cos(a)
        f = math.sin(a) / a
    return (c, f * vx, f * vy, f * vz)


def exp(q: Quat) -> Quat:
    """Quaternion exponential of a pure quaternion ``(0, v)`` (the real part must be 0)."""
    if q[0] != 0.0:
        raise QuaternionError(f"exp of a non-pure quaternion {q!r} (real part must be 0)")
    return exp_v((q[1], q[2], q[3]))


def from_rotation_vector(phi: Vec3) -> Quat:
    """Unit quaternion of the rotation vector φ = angle·axis [rad]: ``exp_v(φ/2)``."""
    return exp_v((0.5 * phi[0], 0.5 * phi[1], 0.5 * phi[2]))


def to_rotation_vector(q: Quat) -> Vec3:
    """Rotation vector (short way) ``2·log_v(q⁺)``, angle in [0, π]."""
    v = log_v(positive(q))
    return (2.0 * v[0], 2.0 * v[1], 2.0 * v[2])


def from_axis_angle(axis: Vec3, angle_rad: float) -> Quat:
    """Rotation by ``angle_rad`` about ``axis`` (normalized here; raises for a zero axis)."""
    n = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    if not n > 0.0:
        raise QuaternionError(f"rotation axis {axis!r} has zero length")
    s = math.sin(0.5 * angle_rad) / n
    return (math.cos(0.5 * angle_rad), s * axis[0], s * axis[1], s * axis[2])


def distance(q: Quat) -> float:
    """Geodesic distance ``‖q‖_SO(3) = 2 |log_v q⁺|`` in [0, π] (paper eq. 6)."""
    w, x, y, z = q
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def angle_between(a: Quat, b: Quat) -> float:
    """Geodesic distance of the rotation taking ``a`` to ``b``: ``‖a⁻¹ ⊗ b‖_SO(3)`` [rad]."""
    return distance(mul(conj(a), b))


# -- kinematics ---------------------------------------------------------------------------
def integrate(q: Quat, omega_B_rad_s: Vec3, dt_s: float) -> Quat:
    """One step of ``q̇ = ½ q ⊗ (0, ω_B)`` (paper eq. 7) for constant body rate over ``dt_s``:
    ``q ⊗ exp_v(ω dt/2)``, renormalized. Exact for a constant rate."""
    h = 0.5 * dt_s
    return normalize(mul(q, exp_v((omega_B_rad_s[0] * h, omega_B_rad_s[1] * h,
                                   omega_B_rad_s[2] * h))))


# -- Euler angles (display only) ----------------------------------------------------------
def from_euler_zyx(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Quat:
    """``q_NB`` of ZYX (yaw-pitch-roll, 3-2-1) Euler angles [rad]: q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


def to_euler_zyx(q: Quat) -> Vec3:
    """ZYX Euler angles (roll, pitch, yaw) [rad] of a unit ``q_NB``; for display and logs only
    (the controller itself never uses Euler angles). Pitch is clipped to ±π/2."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def tilt_cos(q: Quat) -> float:
    """Cosine of the tilt: the NED z component of the body z axis, R_NB[2][2] = 1 - 2(x²+y²)."""
    return 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])


# -- hysteretic short-way switch -----------------------------------------------------------
class HystereticSwitch:
    """Mayhew–Sanfelice–Teel hysteresis for the (·)⁺ operator (paper §III-D1, ref. [19]).

    The memoryless ``positive`` jumps when q0 crosses 0, so arbitrarily small noise can make
    the control chatter around a 180° error. This switch keeps a logic state h ∈ {−1, +1} and
    returns ``h·q``; h flips only when ``h·q0 < −delta``. Before that, the measured quaternion
    is lifted by continuity (its sign chosen closest to the last one), so a flip of the
    representation (q -> −q, the same rotation) changes nothing.

    delta : hysteresis half-width in q0, 0 <= delta < 1 (0 reproduces the memoryless (5)).
    """

    __slots__ = ("_h", "_last", "delta")

    def __init__(self, delta: float) -> None:
        if not 0.0 <= delta < 1.0:
            raise ValueError(f"hysteresis delta {delta!r} must be in [0, 1)")
        self.delta = delta
        self._h = 1.0
        self._last: Quat | None = None

    def reset(self) -> None:
        """Forget the path: the next call starts on the short way (h = sign of q0)."""
        self._last = None

    @property
    def h(self) -> float:
        return self._h

    def apply(self, q: Quat) -> Quat:
        """Return the lifted, hysteresis-switched representative of ``q`` (same rotation)."""
        last = self._last
        if last is None:
            self._h = 1.0
            if q[0] < 0.0:
                q = (-q[0], -q[1], -q[2], -q[3])
        elif q[0] * last[0] + q[1] * last[1] + q[2] * last[2] + q[3] * last[3] < 0.0:
            q = (-q[0], -q[1], -q[2], -q[3])
        self._last = q
        h = self._h
        if h * q[0] < -self.delta:
            h = -h
            self._h = h
        if h > 0.0:
            return q
        return (-q[0], -q[1], -q[2], -q[3])
