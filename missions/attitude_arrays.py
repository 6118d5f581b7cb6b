"""Quaternion arithmetic over whole logs (N x 4 arrays), for metrics and plots.

Hamilton, scalar first ``(w, x, y, z)``, body -> NED, as everywhere in quadhil. The 1 kHz
loop uses ``controller.law.quat`` on plain floats; this is the vectorised twin for post-processing.
"""

from __future__ import annotations

import numpy as np


def quat_conj(q: np.ndarray) -> np.ndarray:
    """(N, 4) -> (N, 4) conjugate."""
    out = np.array(q, dtype=float, copy=True)
    out[..., 1:] *= -1.0
    return out


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton product a ⊗ b (paper eq. 2), (N, 4) x (N, 4) -> (N, 4)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def angle_between_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic distance ‖a⁻¹ ⊗ b‖_SO(3) (paper eq. 6) in degrees, in [0, 180], row-wise.

    Uses 2·atan2(|v|, |w|) of the error quaternion, well conditioned at small angles.
    """
    e = quat_mul(quat_conj(a), b)
    v = np.linalg.norm(e[..., 1:], axis=-1)
    return np.degrees(2.0 * np.arctan2(v, np.abs(e[..., 0])))


def euler_zyx_deg(q: np.ndarray) -> np.ndarray:
    """(N, 4) body->NED quaternions -> (N, 3) roll, pitch, yaw [deg] (ZYX, display only)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.degrees(np.stack((roll, pitch, yaw), axis=-1))
