"""The column dictionary of ``telemetry.csv``: every column's unit and meaning.

``docs/columns.md`` is this table as Markdown (``python -m missions.telemetry_columns``
prints it; a test keeps the file equal to it). Frames: NED inertial, FRD body (DESIGN §4);
Euler angles are ZYX (yaw, pitch, roll); quaternions Hamilton, scalar first, body -> NED.
"""

from __future__ import annotations

from missions.telemetry import TELEMETRY_COLUMNS


def _euler(prefix: str, what: str) -> dict[str, tuple[str, str]]:
    return {f"{prefix}_{a}_deg": ("deg", f"{what}, ZYX Euler {a}") for a in ("roll", "pitch",
                                                                              "yaw")}


def _rates(prefix: str, what: str) -> dict[str, tuple[str, str]]:
    return {f"{prefix}_{c}_rad_s": ("rad/s", f"{what} body rate {c} (FRD {axis})")
            for c, axis in (("p", "x"), ("q", "y"), ("r", "z"))}


def _vec(fmt: str, unit: str, what: str, axes: str = "123") -> dict[str, tuple[str, str]]:
    return {fmt.format(a): (unit, f"{what}, component {a}") for a in axes}


COLUMNS: dict[str, tuple[str, str]] = {
    "t_s": ("s", "mission time (since the first armed tick)"),
    "t_us": ("µs", "simulation time of the tick (HIL_SENSOR time_usec)"),
    **{f"true_q{c}": ("1", f"true attitude q_NB (plant), component {c}") for c in "wxyz"},
    **_euler("true", "true attitude"),
    **_rates("true", "true"),
    **{f"est_q{c}": ("1", f"estimated attitude q_NB (vehicle), component {c}") for c in "wxyz"},
    **_euler("est", "estimated attitude"),
    **_rates("est", "estimated (bias-corrected)"),
    **{f"cmd_q{c}": ("1", f"trajectory generator command q_c (20), component {c}")
       for c in "wxyz"},
    **_euler("cmd", "command q_c"),
    **_rates("cmd", "command ω_c"),
    **{f"ref_q{c}": ("1", f"reference attitude q_r (mission / offboard), component {c}")
       for c in "wxyz"},
    **_euler("ref", "reference q_r"),
    "height_m": ("m", "true height above the start point, positive up (−pos_d_m)"),
    "height_est_m": ("m", "estimated height (vehicle), positive up"),
    "height_sp_m": ("m", "height set point (vehicle)"),
    **_vec("pos_{}_m", "m", "true position of the body origin, NED", "ned"),
    **_vec("vel_{}_m_s", "m/s", "true velocity, NED", "ned"),
    **_vec("u{}", "1", "ESC command u_i in [0, 1] applied by the plant (paper §II-B)", "1234"),
    **_vec("rotor{}_rad_s", "rad/s", "true rotor speed ω_i, geometry profile order", "1234"),
    **_vec("theta{}_hat", "1", "MRAC estimate Θ̂ (27), (35): inertia ratio θ_i, diagonal entry"),
    **_vec("lambda{}_hat", "1/(kg m²)", "MRAC estimate Λ̂ ≈ J⁻¹ (control effectiveness), "
           "diagonal entry"),
    **_vec("taud{}_hat", "rad/s²", "MRAC estimate τ̂_d (disturbance, as angular acceleration)"),
    "adaptive": ("0/1", "MRAC augmentation on"),
    "armed": ("0/1", "vehicle armed"),
    "payload_kg": ("kg", "payload attached in the plant"),
    **_vec("e{}_rad_s", "rad/s", "MRAC model error e = ω^m − ω (body FRD)"),
    **_vec("tau_c{}_N_m", "N m", "commanded torque τ_c after MRAC (body FRD)"),
    **_vec("tau_ach{}_N_m", "N m", "achievable torque of the design motor model (PCH, (37))"),
    "saturation": ("bits", "allocation saturation flags (controller.law.allocation SAT_*)"),
    **_vec("dist_t{}_N_m", "N m", "disturbance torque applied by the plant (body FRD)", "xyz"),
}


def markdown() -> str:
    """``docs/columns.md``: the dictionary as a Markdown table, in the file's column order."""
    lines = [
        "# telemetry.csv columns",
        "",
        "One row per control tick from flight start (`missions.telemetry`). Frames: NED "
        "inertial, FRD body; Euler angles ZYX; quaternions Hamilton, scalar first, body to "
        "NED. Written from `missions/telemetry_columns.py` "
        "(`python -m missions.telemetry_columns > docs/columns.md`).",
        "",
        "| column | unit | meaning |",
        "|---|---|---|",
    ]
    for name in TELEMETRY_COLUMNS:
        unit, meaning = COLUMNS[name]
        lines.append(f"| `{name}` | {unit} | {meaning} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
