"""Mass-property arithmetic of the vehicle with rigidly attached point payloads.

A point mass m_p at body position r (FRD, from the body origin = the unloaded centre of mass)
moves the centre of mass to c' = (m c + m_p r)/(m + m_p) and changes the inertia about the
new centre of mass by the parallel-axis theorem,

    J' = J + m S(c − c') + m_p S(r − c'),   S(d) = |d|² I − d dᵀ,

which adds products of inertia (an 80 g mass at (0.1237, 0.1237, 0) m adds
J'_xy ≈ −1.1e-3 kg m², ``notes/paper_errata.md`` item 7). The PyBullet base takes a diagonal
inertia in a principal frame: ``principal_axes`` diagonalises J'.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from plant.model.frames import InertialOffset, Mat3, Vec3, quat_from_dcm
from plant.model.params import VehicleParams


class MassProperties(NamedTuple):
    """mass_kg; com_B_m (FRD, from the body origin); inertia_B_kg_m2 about the CoM, FRD axes."""

    mass_kg: float
    com_B_m: Vec3
    inertia_B_kg_m2: Mat3


def vehicle_mass_properties(vehicle: VehicleParams) -> MassProperties:
    """The unloaded vehicle: CoM at the body origin."""
    return MassProperties(vehicle.mass_kg, (0.0, 0.0, 0.0), vehicle.inertia_tensor_B())


def _shift(d: Vec3, m: float) -> np.ndarray:
    d = np.asarray(d, dtype=float)
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


def add_point_mass(mp: MassProperties, mass_kg: float, position_B_m: Vec3) -> MassProperties:
    """``mp`` with a point mass rigidly attached at ``position_B_m``."""
    if not mass_kg > 0.0:
        raise ValueError(f"payload mass_kg = {mass_kg!r} must be > 0")
    m0 = mp.mass_kg
    c0 = np.asarray(mp.com_B_m, dtype=float)
    r = np.asarray(position_B_m, dtype=float)
    total = m0 + mass_kg
    c = (m0 * c0 + mass_kg * r) / total
    j = np.asarray(mp.inertia_B_kg_m2, dtype=float) + _shift(c0 - c, m0) + _shift(r - c, mass_kg)
    return MassProperties(total, _vec(c), _mat(j))


def principal_axes(mp: MassProperties) -> tuple[Vec3, InertialOffset]:
    """Principal moments (λ1, λ2, λ3) [kg m²] and the inertial frame (CoM, principal axes).

    The axes are ordered and signed to stay closest to the body axes (identity for a
    diagonal tensor), and form a right-handed frame.
    """
    j = np.asarray(mp.inertia_B_kg_m2, dtype=float)
    if np.count_nonzero(j - np.diag(np.diag(j))) == 0:
        return (j[0, 0], j[1, 1], j[2, 2]), InertialOffset(mp.com_B_m, (1.0, 0.0, 0.0, 0.0))
    vals, vecs = np.linalg.eigh(j)
    order = []
    for axis in range(3):  # body axis -> the eigenvector most aligned with it
        scores = [abs(vecs[axis, k]) if k not in order else -1.0 for k in range(3)]
        order.append(int(np.argmax(scores)))
    r = vecs[:, order]
    for k in range(3):
        if r[k, k] < 0.0:
            r[:, k] = -r[:, k]
    if np.linalg.det(r) < 0.0:  # cannot happen after the sign fix unless degenerate
        r[:, 2] = -r[:, 2]
    moments = vals[order]
    q_BP = quat_from_dcm(_mat(r))
    return (float(moments[0]), float(moments[1]), float(moments[2])), InertialOffset(
        mp.com_B_m, q_BP
    )


def _vec(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _mat(m: np.ndarray) -> Mat3:
    return (_vec(m[0]), _vec(m[1]), _vec(m[2]))
