"""The columns of the plant's per-tick log (``plant.csv``), as ``Simulator.truth_row`` fills them.

Pure data.
"""

from __future__ import annotations

PLANT_LOG_COLUMNS: tuple[str, ...] = (
    "t_us",
    "true_qw", "true_qx", "true_qy", "true_qz",
    "true_p_rad_s", "true_q_rad_s", "true_r_rad_s",
    "pos_n_m", "pos_e_m", "pos_d_m",
    "vel_n_m_s", "vel_e_m_s", "vel_d_m_s",
    "rotor1_rad_s", "rotor2_rad_s", "rotor3_rad_s", "rotor4_rad_s",
    "u1", "u2", "u3", "u4",
    "armed",
    "payload_kg",
    "dist_tx_N_m", "dist_ty_N_m", "dist_tz_N_m",
    "dist_fx_N", "dist_fy_N", "dist_fz_N",
)
"""Columns of ``plant.csv``: t_us [µs]; true attitude q_NB (w, x, y, z); body rates FRD
[rad/s]; position and velocity of the body origin, NED [m, m/s]; rotor speeds in profile
order [rad/s]; applied ESC commands u (0 when disarmed); armed 0/1; attached payload [kg];
disturbance torque and force, body FRD [N m, N]."""
