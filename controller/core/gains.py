"""The parameter table -> the gains of each part of the flight core, and the control law.

``p`` is the table's lookup (``ParamTable.get``: name -> value, names and units in
``controller.core.parameters``). The flight core builds its parts from these at start and
rebuilds the gains on every parameter change (``FlightCore.params_changed``).

Pure: no I/O, no clock.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from controller.law.baseline import AttitudeLaw, PaperBaseline
from controller.law.estimator import EstimatorGains
from controller.law.height import HeightGains
from controller.law.mrac import MracGains
from controller.law.quat import HystereticSwitch
from controller.peers.lee import LeeGeometric, lee_gains
from controller.peers.px4 import Px4Cascade
from controller.peers.px4_gains import px4_gains

if TYPE_CHECKING:
    from controller.core.flight_core import FlightCore

ParamGet = Callable[[str], float]


def attitude_switch(p: ParamGet) -> HystereticSwitch | None:
    """The hysteretic (·)⁺ switch of ATT_HYST / ATT_HYST_DLT, or None (memoryless (5))."""
    if p("ATT_HYST"):
        return HystereticSwitch(p("ATT_HYST_DLT"))
    return None


def retuned_switch(p: ParamGet, switch: HystereticSwitch | None) -> HystereticSwitch | None:
    """``switch`` while it matches ATT_HYST and ATT_HYST_DLT (its memory kept), else the
    switch they ask for now."""
    if switch is not None and p("ATT_HYST") and switch.delta == p("ATT_HYST_DLT"):
        return switch
    return attitude_switch(p)


def estimator_gains(p: ParamGet) -> EstimatorGains:
    return EstimatorGains(
        k_p=p("EST_KP"), k_i=p("EST_KI"), k_mag=p("EST_KMAG"), bias_max=p("EST_BIAS_MAX"),
        acc_gate=p("EST_ACC_GATE"), tilt_gate_rad=p("EST_TILT_GATE"),
        vel_w_rad_s=p("EST_VEL_W"), mag_decl_rad=p("EST_MAG_DECL"),
        height_w_rad_s=p("EST_HGT_W"), ground_alt_m=p("EST_GND_ALT"),
    )


def mrac_gains(p: ParamGet) -> MracGains:
    return MracGains(
        k_e=p("MRAC_KE"), gamma_theta=p("MRAC_G_THETA"), gamma_ell=p("MRAC_G_LAMBDA"),
        gamma_tau=p("MRAC_G_TAU"), sigma_theta=p("MRAC_S_THETA"),
        sigma_ell=p("MRAC_S_LAMBDA"), sigma_tau=p("MRAC_S_TAU"), k_f=p("MRAC_KF"),
        theta_max=p("MRAC_TH_MAX"), ell_min=p("MRAC_L_MIN"), ell_max=p("MRAC_L_MAX"),
        tau_d_max=p("MRAC_TAUD_MAX"), eps=p("MRAC_PROJ_EPS"),
    )


def height_gains(p: ParamGet) -> HeightGains:
    return HeightGains(k_p=p("HGT_KP"), k_d=p("HGT_KD"), k_i=p("HGT_KI"),
                       i_max=p("HGT_I_MAX"), a_max=p("HGT_ACC_MAX"),
                       v_max=p("HGT_V_MAX"), cos_min=p("HGT_COS_MIN"),
                       kappa_tau_s=p("HGT_KAPPA_TAU"))


LawFactory = Callable[["FlightCore"], AttitudeLaw]


def _paper_law(core: FlightCore) -> AttitudeLaw:
    p = core.params.get
    return PaperBaseline(core.design.inertia_kg_m2, p("ATT_KQ"), p("ATT_KW"), attitude_switch(p))


def _px4_law(core: FlightCore) -> AttitudeLaw:
    return Px4Cascade(core.design, core.geometry, core.dt, px4_gains(core.params.get))


def _lee_law(core: FlightCore) -> AttitudeLaw:
    return LeeGeometric(core.design, lee_gains(core.params.get))


# Control laws by VehicleSetup.law: the paper's and the peer laws "px4" and "lee".
LAW_FACTORIES: dict[str, LawFactory] = {"paper": _paper_law, "px4": _px4_law, "lee": _lee_law}
