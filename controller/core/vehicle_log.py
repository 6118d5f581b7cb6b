"""The columns of the vehicle's per-tick log (``vehicle.csv``), as the flight core fills them.

Pure data: no I/O.
"""

from __future__ import annotations

import math


def _xyz(prefix: str, suffix: str = "") -> tuple[str, str, str]:
    return tuple(f"{prefix}{i}{suffix}" for i in (1, 2, 3))  # type: ignore[return-value]


VEHICLE_LOG_COLUMNS: tuple[str, ...] = (
    "t_us", "mission_t_us", "armed", "adaptive",
    "est_qw", "est_qx", "est_qy", "est_qz", "est_p_rad_s", "est_q_rad_s", "est_r_rad_s",
    "cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz", "cmd_p_rad_s", "cmd_q_rad_s", "cmd_r_rad_s",
    "ref_qw", "ref_qx", "ref_qy", "ref_qz",
    "height_sp_m", "height_est_m", "vz_up_est_m_s",
    "u1", "u2", "u3", "u4",
    "theta1_hat", "theta2_hat", "theta3_hat",
    "lambda1_hat", "lambda2_hat", "lambda3_hat",
    "taud1_hat", "taud2_hat", "taud3_hat",
    *_xyz("e", "_rad_s"),
    *_xyz("tau_b", "_N_m"), *_xyz("tau_c", "_N_m"), *_xyz("tau_sat", "_N_m"),
    *_xyz("tau_ach", "_N_m"),
    "thrust_cmd_N", "thrust_ach_N", "saturation",
    *_xyz("gyro_bias", "_rad_s"),
)
"""Columns of ``vehicle.csv``. Attitudes are logged as quaternions only: the ZYX Euler angles
of DESIGN §7 (``cmd_roll_deg`` ...) cost two conversions a tick and are derived after the
flight from ``cmd_q*`` and ``ref_q*`` by ``missions.telemetry``."""

# An idle (disarmed) row from cmd_qw to the gyro bias: NaN, but 0 for the motor commands and
# the saturation flags; the estimate before it and the gyro bias after it are filled per tick.
IDLE_MIDDLE = tuple(
    0.0 if c in ("u1", "u2", "u3", "u4") else 0 if c == "saturation" else math.nan
    for c in VEHICLE_LOG_COLUMNS[
        VEHICLE_LOG_COLUMNS.index("cmd_qw"):VEHICLE_LOG_COLUMNS.index("gyro_bias1_rad_s")
    ]
)
