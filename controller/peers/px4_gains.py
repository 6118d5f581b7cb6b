"""The gains of PX4's attitude cascade (``controller.peers.px4``): PX4's parameters by name
(``PX4_PARAM_SPECS``, PX4's MC_ names with PX4_, rates and limits in SI), the gains record
``Px4Gains`` with PX4's defaults, and the record from a parameter table (``px4_gains``).

Pure: no I/O, no clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields

from controller.law.param_table import ParamSpec
from controller.law.quat import Vec3
from controller.peers.common import check_finite

TORQUE_NORMS = ("authority", "px4")  # PX4_TQ_NORM 0, 1
_DEG = math.pi / 180.0

# -- parameters: PX4's names with PX4_ for MC_ (rates and limits in SI, rad/s) --------------
PX4_PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("PX4_ROLL_P", 6.5, 0.0, 12.0, "1/s", "PX4 roll attitude P (MC_ROLL_P)"),
    ParamSpec("PX4_PITCH_P", 6.5, 0.0, 12.0, "1/s", "PX4 pitch attitude P (MC_PITCH_P)"),
    ParamSpec("PX4_YAW_P", 2.8, 0.0, 5.0, "1/s", "PX4 yaw attitude P (MC_YAW_P)"),
    ParamSpec("PX4_YAW_WEIGHT", 0.4, 0.0, 1.0, "1", "PX4 yaw weight of the error (MC_YAW_WEIGHT)"),
    ParamSpec("PX4_RR_MAX", round(220.0 * _DEG, 6), 0.0, 31.4, "rad/s",
              "PX4 roll rate limit (MC_ROLLRATE_MAX 220 deg/s)"),
    ParamSpec("PX4_PR_MAX", round(220.0 * _DEG, 6), 0.0, 31.4, "rad/s",
              "PX4 pitch rate limit (MC_PITCHRATE_MAX 220 deg/s)"),
    ParamSpec("PX4_YR_MAX", round(200.0 * _DEG, 6), 0.0, 31.4, "rad/s",
              "PX4 yaw rate limit (MC_YAWRATE_MAX 200 deg/s)"),
    ParamSpec("PX4_RR_P", 0.15, 0.0, 0.5, "s/rad", "PX4 roll rate P, normalized (MC_ROLLRATE_P)"),
    ParamSpec("PX4_RR_I", 0.2, 0.0, 10.0, "1/rad", "PX4 roll rate I (MC_ROLLRATE_I)"),
    ParamSpec("PX4_RR_D", 0.003, 0.0, 0.01, "s^2/rad", "PX4 roll rate D (MC_ROLLRATE_D)"),
    ParamSpec("PX4_RR_FF", 0.0, 0.0, 1.0, "s/rad", "PX4 roll rate feed-forward (MC_ROLLRATE_FF)"),
    ParamSpec("PX4_RR_ILIM", 0.3, 0.0, 1.0, "1", "PX4 roll rate integrator limit (MC_RR_INT_LIM)"),
    ParamSpec("PX4_PR_P", 0.15, 0.0, 0.6, "s/rad", "PX4 pitch rate P (MC_PITCHRATE_P)"),
    ParamSpec("PX4_PR_I", 0.2, 0.0, 10.0, "1/rad", "PX4 pitch rate I (MC_PITCHRATE_I)"),
    ParamSpec("PX4_PR_D", 0.003, 0.0, 0.01, "s^2/rad", "PX4 pitch rate D (MC_PITCHRATE_D)"),
    ParamSpec("PX4_PR_FF", 0.0, 0.0, 1.0, "s/rad", "PX4 pitch rate FF (MC_PITCHRATE_FF)"),
    ParamSpec("PX4_PR_ILIM", 0.3, 0.0, 1.0, "1", "PX4 pitch rate integrator limit (MC_PR_INT_LIM)"),
    ParamSpec("PX4_YR_P", 0.2, 0.0, 0.6, "s/rad", "PX4 yaw rate P (MC_YAWRATE_P)"),
    ParamSpec("PX4_YR_I", 0.1, 0.0, 10.0, "1/rad", "PX4 yaw rate I (MC_YAWRATE_I)"),
    ParamSpec("PX4_YR_D", 0.0, 0.0, 0.01, "s^2/rad", "PX4 yaw rate D (MC_YAWRATE_D)"),
    ParamSpec("PX4_YR_FF", 0.0, 0.0, 1.0, "s/rad", "PX4 yaw rate FF (MC_YAWRATE_FF)"),
    ParamSpec("PX4_YR_ILIM", 0.3, 0.0, 1.0, "1", "PX4 yaw rate integrator limit (MC_YR_INT_LIM)"),
    ParamSpec("PX4_DGYRO_CUT", 20.0, 0.0, 200.0, "Hz",
              "PX4 D-term filter cutoff, 0 off (IMU_DGYRO_CUTOFF)"),
    ParamSpec("PX4_YAW_TQ_CUT", 2.0, 0.0, 10.0, "Hz",
              "PX4 yaw torque low-pass, 0 off (MC_YAW_TQ_CUTOFF)"),
    ParamSpec("PX4_TQ_NORM", 1, 0, 1, "enum",
              "torque unit of normalized 1: 0 authority at mid thrust, 1 PX4 mixer", kind="int"),
)


@dataclass(frozen=True)
class Px4Gains:
    """PX4's attitude and rate gains, per axis (roll, pitch, yaw); defaults are PX4's.

    att_p [1/s] : MC_ROLL_P, MC_PITCH_P, MC_YAW_P; yaw_weight : MC_YAW_WEIGHT in [0, 1];
    rate_max_rad_s : MC_ROLLRATE_MAX ... (PX4 states them in °/s);
    rate_p [s/rad], rate_i [1/rad], rate_d [s²/rad], rate_ff [s/rad] : the rate PID, normalized
    torque per rad/s (MC_*RATE_K folded in); int_lim : MC_RR_INT_LIM ... (normalized);
    dgyro_cutoff_hz : IMU_DGYRO_CUTOFF, 0 = unfiltered; yaw_tq_cutoff_hz : MC_YAW_TQ_CUTOFF,
    0 = off; torque_norm : "authority" or "px4" (module docstring).
    """

    att_p: Vec3 = (6.5, 6.5, 2.8)
    yaw_weight: float = 0.4
    rate_max_rad_s: Vec3 = (220.0 * _DEG, 220.0 * _DEG, 200.0 * _DEG)
    rate_p: Vec3 = (0.15, 0.15, 0.2)
    rate_i: Vec3 = (0.2, 0.2, 0.1)
    rate_d: Vec3 = (0.003, 0.003, 0.0)
    rate_ff: Vec3 = (0.0, 0.0, 0.0)
    int_lim: Vec3 = (0.3, 0.3, 0.3)
    dgyro_cutoff_hz: float = 20.0
    yaw_tq_cutoff_hz: float = 2.0
    torque_norm: str = "px4"

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "torque_norm":
                if v not in TORQUE_NORMS:
                    allowed = ", ".join(map(repr, TORQUE_NORMS))
                    raise ValueError(f"Px4Gains.torque_norm = {v!r}: allowed {allowed}")
                continue
            vals = v if isinstance(v, tuple) else (v,)
            if isinstance(v, tuple) and len(v) != 3:
                raise ValueError(f"Px4Gains.{f.name} = {v!r}: need 3 values (roll, pitch, yaw)")
            check_finite(f"Px4Gains.{f.name}", vals)
            if any(x < 0.0 for x in vals):
                raise ValueError(f"Px4Gains.{f.name} = {v!r}: must be >= 0")
        if self.yaw_weight > 1.0:
            raise ValueError(f"Px4Gains.yaw_weight = {self.yaw_weight!r}: must be in [0, 1]")


def px4_gains(get: Callable[[str], float]) -> Px4Gains:
    """The gains from a parameter getter (``FlightCore.params.get``) by PX4_PARAM_SPECS names."""

    def v3(fmt: str) -> Vec3:
        return (float(get(fmt.format("RR"))), float(get(fmt.format("PR"))),
                float(get(fmt.format("YR"))))

    return Px4Gains(
        att_p=(float(get("PX4_ROLL_P")), float(get("PX4_PITCH_P")), float(get("PX4_YAW_P"))),
        yaw_weight=float(get("PX4_YAW_WEIGHT")),
        rate_max_rad_s=v3("PX4_{}_MAX"),
        rate_p=v3("PX4_{}_P"), rate_i=v3("PX4_{}_I"), rate_d=v3("PX4_{}_D"),
        rate_ff=v3("PX4_{}_FF"), int_lim=v3("PX4_{}_ILIM"),
        dgyro_cutoff_hz=float(get("PX4_DGYRO_CUT")),
        yaw_tq_cutoff_hz=float(get("PX4_YAW_TQ_CUT")),
        torque_norm=TORQUE_NORMS[int(get("PX4_TQ_NORM"))],
    )
