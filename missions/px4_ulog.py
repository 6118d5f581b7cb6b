"""What PX4's ULog says about its estimator on our plant (read with pyulog, PX4's own reader).

``ekf_errors(ulog, t_ready_us, t_arm_us, t_land_us, t_disarm_us)`` compares EKF2's output
with the plant's ground truth PX4 logged beside it (``*_groundtruth``, from our
HIL_STATE_QUATERNION), per phase, all in PX4's clock (= the plant's simulation time):

* height: −z of ``vehicle_local_position`` against the truth's height change since PX4's
  first ground-truth sample (power-on);
* relative altitude: −(z − home z) of ``vehicle_local_position`` and ``home_position``
  against the true height above the take-off point (the truth at arming);
* attitude: the angle of q_est⁻¹ ⊗ q_true (``vehicle_attitude`` against
  ``vehicle_attitude_groundtruth``) [deg], and its two parts: tilt (the angle between the
  estimated and the true body z axis) and heading (the ZYX yaw difference) [deg].

Phases: ``ground`` from PX4 ready to arm (EKF2 aligned, health checks passed) to arming,
``hover`` the last ``hover_window_s`` before the landing command, ``flight`` while
airborne (the truth more than ``airborne_m`` above the take-off point, arming to disarm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PHASES = ("ground", "hover", "flight")


@dataclass(frozen=True)
class EkfErrors:
    """Max absolute errors per phase: height [m], relative altitude [m], attitude [deg]."""

    height_m: dict[str, float]
    rel_alt_m: dict[str, float]
    attitude_deg: dict[str, float]
    tilt_deg: dict[str, float]
    heading_deg: dict[str, float]
    gnss_hgt_innov_m: tuple[float, float]  # min, max of estimator_aid_src_gnss_hgt innovation


def load(path: str | Path, topics: tuple[str, ...]) -> dict[str, dict[str, np.ndarray]]:
    """{topic: {field: array}} of the first instance of each topic (``KeyError`` names a
    topic the log lacks)."""
    from pyulog import ULog

    log = ULog(str(path), message_name_filter_list=list(topics))
    out: dict[str, dict[str, np.ndarray]] = {}
    for d in log.data_list:
        if d.multi_id == 0 and d.name in topics:
            out[d.name] = {k: np.asarray(v) for k, v in d.data.items()}
    missing = [t for t in topics if t not in out]
    if missing:
        raise KeyError(f"{path}: no {', '.join(missing)} in the ULog")
    return out


def _at(t: np.ndarray, tt: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v(tt) sampled at t (held from each sample on)."""
    idx = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(tt) - 1)
    return v[idx]


def body_z_N(q: np.ndarray) -> np.ndarray:
    """Rows of the body z axis in NED of unit quaternions q_NB (w, x, y, z)."""
    w, x, y, z = q.T
    return np.stack((2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)), 1)


def yaw_deg(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    return np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def quat_angle_deg(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Angle [deg] between rows of unit quaternions (w, x, y, z)."""
    dot = np.abs(np.sum(qa * qb, axis=1))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))


def ekf_errors(path: str | Path, t_ready_us: int, t_arm_us: int, t_land_us: int,
               t_disarm_us: int, hover_window_s: float = 5.0,
               airborne_m: float = 0.3) -> EkfErrors:
    d = load(path, ("vehicle_local_position", "vehicle_local_position_groundtruth",
                    "home_position", "vehicle_attitude", "vehicle_attitude_groundtruth",
                    "estimator_aid_src_gnss_hgt"))
    lp, gt = d["vehicle_local_position"], d["vehicle_local_position_groundtruth"]
    home, att, gta = d["home_position"], d["vehicle_attitude"], d["vehicle_attitude_groundtruth"]
    gnss = d["estimator_aid_src_gnss_hgt"]
    fused = gnss["fused"] > 0
    t = lp["timestamp"].astype(np.int64)
    gt_t = gt["timestamp"].astype(np.int64)
    true_z = _at(t, gt_t, gt["z"])
    true_h = -(true_z - gt["z"][0])
    true_z_arm = _at(np.array([t_arm_us]), gt_t, gt["z"])[0]
    true_above = -(true_z - true_z_arm)
    h_err = np.abs(-lp["z"] - true_h)
    home_z = _at(t, home["timestamp"].astype(np.int64), home["z"])
    rel_err = np.abs(-(lp["z"] - home_z) - true_above)
    ta = att["timestamp"].astype(np.int64)
    q_est = np.stack([att[f"q[{i}]"] for i in range(4)], 1)
    q_true = _at(ta, gta["timestamp"].astype(np.int64),
                 np.stack([gta[f"q[{i}]"] for i in range(4)], 1))
    a_err = quat_angle_deg(q_est, q_true)
    cos_tilt = np.sum(body_z_N(q_est) * body_z_N(q_true), axis=1)
    t_err = np.degrees(np.arccos(np.clip(cos_tilt, -1.0, 1.0)))
    y_err = np.abs((yaw_deg(q_est) - yaw_deg(q_true) + 180.0) % 360.0 - 180.0)
    up = gt_t[(-(gt["z"] - true_z_arm) > airborne_m) & (gt_t > t_arm_us) & (gt_t < t_disarm_us)]
    if not len(up):
        raise ValueError(f"{path}: the vehicle never rose {airborne_m} m above the take-off point")
    windows = {
        "ground": (t_ready_us, t_arm_us),
        "hover": (t_land_us - round(hover_window_s * 1e6), t_land_us),
        "flight": (int(up[0]), int(up[-1])),
    }

    def worst(times: np.ndarray, err: np.ndarray, phase: str) -> float:
        lo, hi = windows[phase]
        m = (times >= lo) & (times < hi)
        return float(np.max(err[m])) if m.any() else math.nan

    rel = {p: worst(t, rel_err, p) for p in PHASES}
    innov = gnss["innovation"][fused] if fused.any() else np.array([math.nan])
    return EkfErrors(
        height_m={p: worst(t, h_err, p) for p in PHASES},
        rel_alt_m=rel,
        attitude_deg={p: worst(ta, a_err, p) for p in PHASES},
        tilt_deg={p: worst(ta, t_err, p) for p in PHASES},
        heading_deg={p: worst(ta, y_err, p) for p in PHASES},
        gnss_hgt_innov_m=(float(np.min(innov)), float(np.max(innov))),
    )
