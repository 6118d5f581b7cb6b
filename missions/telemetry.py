"""``telemetry.csv`` (DESIGN §7): the plant's truth log and the vehicle's log, joined per tick.

The plant writes ``plant.csv`` (``plant.physics.plant_log.PLANT_LOG_COLUMNS``), the vehicle
``vehicle.csv`` (``controller.core.vehicle_log.VEHICLE_LOG_COLUMNS``); both rows of a tick carry
the same ``t_us``. The join keeps the ticks both ends completed from flight start on
(``mission_t_us >= 0``), puts mission time in ``t_s``, adds the ZYX Euler angles of the
true attitude, of the estimate, of the command q_c and of the reference q_r (the vehicle
logs quaternions only) and the true height, and writes every value with ``repr`` so that two
identical runs give byte-identical files. Every column's meaning and unit:
``missions.telemetry_columns`` (and ``docs/columns.md``, written from it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hil_bridge.ticklog import read_ticklog, write_csv
from missions.attitude_arrays import euler_zyx_deg

# the columns taken as they are from the plant's and from the vehicle's log (the rest derived)
FROM_PLANT = (
    "true_qw", "true_qx", "true_qy", "true_qz",
    "true_p_rad_s", "true_q_rad_s", "true_r_rad_s",
    "pos_n_m", "pos_e_m", "pos_d_m", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s",
    "rotor1_rad_s", "rotor2_rad_s", "rotor3_rad_s", "rotor4_rad_s",
    "u1", "u2", "u3", "u4", "payload_kg",
    "dist_tx_N_m", "dist_ty_N_m", "dist_tz_N_m",
)  # fmt: skip
FROM_VEHICLE = (
    "est_qw", "est_qx", "est_qy", "est_qz", "est_p_rad_s", "est_q_rad_s", "est_r_rad_s",
    "cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz", "cmd_p_rad_s", "cmd_q_rad_s", "cmd_r_rad_s",
    "ref_qw", "ref_qx", "ref_qy", "ref_qz",
    "height_sp_m", "height_est_m",
    "theta1_hat", "theta2_hat", "theta3_hat", "lambda1_hat", "lambda2_hat", "lambda3_hat",
    "taud1_hat", "taud2_hat", "taud3_hat", "adaptive", "armed",
    "e1_rad_s", "e2_rad_s", "e3_rad_s",
    "tau_c1_N_m", "tau_c2_N_m", "tau_c3_N_m",
    "tau_ach1_N_m", "tau_ach2_N_m", "tau_ach3_N_m",
    "saturation",
)  # fmt: skip
TELEMETRY_COLUMNS: tuple[str, ...] = (
    "t_s", "t_us",
    "true_qw", "true_qx", "true_qy", "true_qz",
    "true_roll_deg", "true_pitch_deg", "true_yaw_deg",
    "true_p_rad_s", "true_q_rad_s", "true_r_rad_s",
    "est_qw", "est_qx", "est_qy", "est_qz", "est_roll_deg", "est_pitch_deg", "est_yaw_deg",
    "est_p_rad_s", "est_q_rad_s", "est_r_rad_s",
    "cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz", "cmd_roll_deg", "cmd_pitch_deg", "cmd_yaw_deg",
    "cmd_p_rad_s", "cmd_q_rad_s", "cmd_r_rad_s",
    "ref_qw", "ref_qx", "ref_qy", "ref_qz", "ref_roll_deg", "ref_pitch_deg", "ref_yaw_deg",
    "height_m", "height_est_m", "height_sp_m",
    "pos_n_m", "pos_e_m", "pos_d_m", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s",
    "u1", "u2", "u3", "u4",
    "rotor1_rad_s", "rotor2_rad_s", "rotor3_rad_s", "rotor4_rad_s",
    "theta1_hat", "theta2_hat", "theta3_hat", "lambda1_hat", "lambda2_hat", "lambda3_hat",
    "taud1_hat", "taud2_hat", "taud3_hat",
    "adaptive", "armed", "payload_kg",
    "e1_rad_s", "e2_rad_s", "e3_rad_s",
    "tau_c1_N_m", "tau_c2_N_m", "tau_c3_N_m",
    "tau_ach1_N_m", "tau_ach2_N_m", "tau_ach3_N_m",
    "saturation",
    "dist_tx_N_m", "dist_ty_N_m", "dist_tz_N_m",
)  # fmt: skip


_atan2 = np.frompyfunc(math.atan2, 2, 1)
_asin = np.frompyfunc(math.asin, 1, 1)


def euler_zyx_deg_libm(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions -> (N, 3) ZYX roll, pitch, yaw [deg], bit for bit what the flight
    core's ``controller.law.quat.to_euler_zyx`` and ``math.degrees`` give for each row: the same
    arithmetic with the math module's atan2/asin (numpy's vectorised arctan2 and arcsin can
    differ from them in the last bit). About 2 µs a row."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    roll = _atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = _asin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = _atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.degrees(np.stack((roll, pitch, yaw), axis=-1).astype(float))


class TelemetryError(RuntimeError):
    """The logs cannot be joined (missing file, column or common tick)."""


def read_log(path: str | Path) -> tuple[list[str], np.ndarray]:
    """A tick log as (header, float array): the CSV, or the binary a killed run left."""
    try:
        return read_ticklog(path)
    except FileNotFoundError as exc:
        raise TelemetryError(str(exc)) from None
    except ValueError as exc:
        raise TelemetryError(f"{path}: not a tick log: {exc}") from None


def merge_logs(plant_csv: str | Path, vehicle_csv: str | Path, out_csv: str | Path) -> int:
    """Join the two logs into ``out_csv``; returns the number of rows written."""
    data = join_logs(plant_csv, vehicle_csv)
    write_csv(out_csv, TELEMETRY_COLUMNS, data)
    return len(data)


def join_logs(plant_csv: str | Path, vehicle_csv: str | Path) -> np.ndarray:
    """The telemetry of the two logs: N x len(TELEMETRY_COLUMNS) floats, one row per tick."""
    p_head, p = read_log(plant_csv)
    v_head, v = read_log(vehicle_csv)
    for name, head, src, need in (
        ("plant", p_head, plant_csv, FROM_PLANT),
        ("vehicle", v_head, vehicle_csv, (*FROM_VEHICLE, "mission_t_us")),
    ):
        missing = [c for c in ("t_us", *need) if c not in head]
        if missing:
            raise TelemetryError(f"{src}: {name} log lacks columns {missing}")
    pi = {c: i for i, c in enumerate(p_head)}
    vi = {c: i for i, c in enumerate(v_head)}
    v = v[v[:, vi["mission_t_us"]] >= 0]
    p_t = p[:, pi["t_us"]].astype(np.int64)
    v_t = v[:, vi["t_us"]].astype(np.int64)
    common, ip, iv = np.intersect1d(p_t, v_t, assume_unique=True, return_indices=True)
    if not len(common):
        raise TelemetryError(
            f"{plant_csv} and {vehicle_csv} share no tick of flight (plant {len(p_t)} rows, "
            f"vehicle {len(v_t)} rows from flight start)"
        )
    p, v = p[ip], v[iv]
    cols: dict[str, np.ndarray] = {}
    cols["t_us"] = common
    mission_t = v[:, vi["mission_t_us"]].astype(np.int64)
    cols["t_s"] = mission_t * 1e-6
    for c in FROM_PLANT:
        cols[c] = p[:, pi[c]]
    for c in FROM_VEHICLE:
        cols[c] = v[:, vi[c]]
    q_true = np.stack([cols[f"true_q{c}"] for c in "wxyz"], -1)
    euler = euler_zyx_deg(q_true)
    cols["true_roll_deg"], cols["true_pitch_deg"], cols["true_yaw_deg"] = euler.T
    for src in ("est", "cmd", "ref"):
        q = np.stack([cols[f"{src}_q{c}"] for c in "wxyz"], -1)
        angles = euler_zyx_deg_libm(q)
        cols[f"{src}_roll_deg"], cols[f"{src}_pitch_deg"], cols[f"{src}_yaw_deg"] = angles.T
    cols["height_m"] = -cols["pos_d_m"]
    return np.stack([np.asarray(cols[c], dtype=float) for c in TELEMETRY_COLUMNS], axis=-1)
