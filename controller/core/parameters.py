"""The one table of the controller's parameters: every gain and switch, by MAVLink name.

Names are at most 16 characters (MAVLink ``param_id``), upper case; mission ``[controller]``
keys are these names, matched without regard to case. Units are SI as the algorithm uses
them (rad, rad/s, s); booleans are int 0/1. The vehicle process exposes the table over the
MAVLink parameter protocol; ``FlightCore.params_changed()`` rebuilds the gains.

Defaults, tuned on the PyBullet plant (tests/controller/test_ctl_closed_loop.py): ω0 = 22,
D = 1.6, k_q = 300, k_ω = 17 (nominal ω_n = √(k_q/2) = 12.2 rad/s, ζ = 0.69). The
prototype's k_q = 150, k_ω = 16 (paper_errata.md) meet the nominal figures too, but then the
rough design (Λ/Λ_D = 0.46) leaves the baseline so well damped that it overshoots by only
~8 %, not the ≥ 15 % of the paper's Fig. 4; with these gains it overshoots by ~20 % and the
nominal loop keeps a 20 ms margin on the rise time. MRAC: k_e = 30, γ_ℓ = 0.3 (Λ̂ found within
one pulse), γ_τ = 200 (an 80 g payload absorbed in ~0.3 s). Estimator gains after Mahony and
PX4's attitude_estimator_q (notes/control_plant.md §5), GPS aiding at 0.8 rad/s.
"""

from __future__ import annotations

from controller.law.param_table import ParamSpec, ParamTable
from controller.peers.lee import LEE_PARAM_SPECS
from controller.peers.px4_gains import PX4_PARAM_SPECS

_B = dict(kind="int", unit="bool")

PARAM_SPECS: tuple[ParamSpec, ...] = (
    # trajectory generator (20)
    ParamSpec("ATT_W0", 22.0, 1.0, 200.0, "rad/s", "generator bandwidth ω0 (20)"),
    ParamSpec("ATT_D", 1.6, 0.1, 10.0, "1", "generator damping D (20)"),
    ParamSpec("ATT_TG_HEDGE", 0, 0, 1, description="hedge the generator with PCH too (37)", **_B),
    # baseline (24)
    ParamSpec("ATT_KQ", 300.0, 0.0, 20000.0, "1/s^2", "baseline attitude gain k_q (24)"),
    ParamSpec("ATT_KW", 17.0, 0.0, 1000.0, "1/s", "baseline rate gain k_ω (24)"),
    ParamSpec("ATT_HYST", 1, 0, 1, description="hysteretic (1) or memoryless (0) (·)⁺ (5)", **_B),
    ParamSpec("ATT_HYST_DLT", 0.2, 0.0, 0.9, "1", "hysteresis half-width δ in q0"),
    # MRAC (30)-(43)
    ParamSpec("ADAPTIVE", 0, 0, 1, description="MRAC augmentation on (32)", **_B),
    ParamSpec("MRAC_KE", 30.0, 0.1, 2000.0, "1/s", "closed-loop reference model gain k_e (30)"),
    ParamSpec("MRAC_G_THETA", 2.0, 0.0, 1e4, "s^2/rad^3", "update gain Γ_Θ (35)"),
    ParamSpec("MRAC_G_LAMBDA", 0.3, 0.0, 100.0, "s^2/rad^2", "update gain of ℓ = Λ̂/Λ_D (35)"),
    ParamSpec("MRAC_G_TAU", 200.0, 0.0, 1e5, "1/s^2", "update gain γ_τ of τ̂_d (35)"),
    ParamSpec("MRAC_S_THETA", 0.1, 0.0, 100.0, "rad^2/s^2", "e-modification σ_Θ (35)"),
    ParamSpec("MRAC_S_LAMBDA", 0.1, 0.0, 100.0, "rad/s^2", "e-modification σ_Λ (35)"),
    ParamSpec("MRAC_S_TAU", 0.01, 0.0, 100.0, "s^2/rad", "e-modification σ_τ (35)"),
    ParamSpec("MRAC_KF", 1.0, 0.0, 1000.0, "rad^3/s^3", "smelt-petal pull k_F (43)"),
    ParamSpec("MRAC_TH_MAX", 0.98, 0.1, 0.999, "1", "bound of the cube |θ_i| (38)"),
    ParamSpec("MRAC_L_MIN", 0.25, 0.05, 1.0, "1", "lower bound of Λ̂/Λ_D (> 0: Λ̂ ≻ 0)"),
    ParamSpec("MRAC_L_MAX", 3.0, 1.0, 20.0, "1", "upper bound of Λ̂/Λ_D"),
    ParamSpec("MRAC_TAUD_MAX", 60.0, 0.0, 1000.0, "rad/s^2", "bound of |τ̂_d,i|"),
    ParamSpec("MRAC_PROJ_EPS", 0.1, 0.01, 1.0, "1", "projection tolerance ε"),
    ParamSpec("MRAC_PCH", 1, 0, 1, description="hedge τ_c -> τ_c* in (35)-(36) (37)", **_B),
    # height hold
    ParamSpec("HGT_KP", 6.0, 0.0, 100.0, "1/s^2", "height error gain"),
    ParamSpec("HGT_KD", 4.0, 0.0, 100.0, "1/s", "vertical speed gain"),
    ParamSpec("HGT_KI", 1.0, 0.0, 100.0, "1/s^2", "climb-rate error integral gain"),
    ParamSpec("HGT_I_MAX", 5.0, 0.0, 20.0, "m/s^2", "integral authority"),
    ParamSpec("HGT_ACC_MAX", 6.0, 0.5, 30.0, "m/s^2", "vertical acceleration command limit"),
    ParamSpec("HGT_V_MAX", 1.5, 0.1, 20.0, "m/s", "climb and sink rate limit"),
    ParamSpec("HGT_COS_MIN", 0.5, 0.1, 1.0, "1", "lowest tilt cosine of the feed-forward"),
    ParamSpec("HGT_KAPPA_TAU", 0.1, 0.0, 10.0, "s", "thrust effectiveness estimate (0 off)"),
    # estimator (Mahony complementary filter, PX4 attitude_estimator_q)
    ParamSpec("EST_KP", 2.0, 0.0, 20.0, "rad/s", "accelerometer correction gain k_P"),
    ParamSpec("EST_KI", 0.3, 0.0, 20.0, "1/s", "gyro bias gain k_I"),
    ParamSpec("EST_KMAG", 1.0, 0.0, 20.0, "rad/s", "magnetometer (yaw only) gain"),
    ParamSpec("EST_BIAS_MAX", 0.1, 0.0, 1.0, "rad/s", "gyro bias estimate limit"),
    ParamSpec("EST_ACC_GATE", 0.15, 0.0, 1.0, "g", "skip accel correction if | |a| - g | > this"),
    ParamSpec("EST_VEL_W", 0.8, 0.0, 10.0, "rad/s", "GPS velocity aiding bandwidth (0 off)"),
    ParamSpec("EST_TILT_GATE", 0.07, 0.0, 1.5, "rad", "no accel fusion above this tilt (0 off)"),
    ParamSpec("EST_MAG_DECL", 0.05945, -3.1416, 3.1416, "rad", "magnetic declination"),
    ParamSpec("EST_HGT_W", 1.0, 0.1, 20.0, "rad/s", "baro/accel height filter crossover"),
    ParamSpec("EST_GND_ALT", 488.0, -500.0, 9000.0, "m", "ground altitude AMSL (baro reference)"),
    # the peer laws of the comparison: their modules own their defaults
    *PX4_PARAM_SPECS,
    *LEE_PARAM_SPECS,
)


def make_param_table() -> ParamTable:
    """A fresh table with every default."""
    return ParamTable(PARAM_SPECS)
