"""The peer laws inside the real flight core, flying the PyBullet plant over the in-memory link
(tests/controller/ctl_harness.py), and their parameters beside the flight core's table.

Until the laws are registered in ``controller.core.flight_core.LAW_FACTORIES`` (and their
parameters in ``controller.core.parameters``), the tests add them to the dictionary locally with
the factories below, which are the ones proposed for registration: they read the PX4_* /
LEE_* parameters when the table has them, the dataclass defaults (the same values) otherwise.
The PX4 law's anti-windup feedback is wired the way the flight core is asked to: the
allocator's input torque and its saturated output after each allocation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ctl_harness import fly

from controller.core import flight_core
from controller.core.parameters import PARAM_SPECS
from controller.core.setup import LAWS, VehicleSetup
from controller.law.events import RollPulses
from controller.law.param_table import MAX_NAME_LEN, ParamTable
from controller.peers.lee import LEE_PARAM_SPECS, LeeGains, LeeGeometric, lee_gains
from controller.peers.px4 import Px4Cascade
from controller.peers.px4_gains import PX4_PARAM_SPECS, Px4Gains, px4_gains
from missions.metrics import mean_over
from missions.metrics import roll_step_figures as roll_steps
from plant.model.events import AttachPayload
from plant.model.setup import PlantSetup

R = math.radians
PAYLOAD_KG, PAYLOAD_AT = 0.08, (0.1237, 0.1237, 0.0)


def _px4_law(core):
    p = core.params
    gains = px4_gains(p.get) if "PX4_ROLL_P" in p else Px4Gains()
    return Px4Cascade(core.design, core.geometry, core.dt, gains)


def _lee_law(core):
    p = core.params
    return LeeGeometric(core.design, lee_gains(p.get) if "LEE_WN" in p else LeeGains())


def _core(vs: VehicleSetup) -> flight_core.FlightCore:
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(flight_core.LAW_FACTORIES, "px4", _px4_law)
        mp.setitem(flight_core.LAW_FACTORIES, "lee", _lee_law)
        core = flight_core.FlightCore(vs)
    feedback = getattr(core.law, "saturation_feedback", None)
    if feedback is not None:
        allocate = core.alloc.allocate

        def allocate_with_feedback(tx, ty, tz, thrust):
            res = allocate(tx, ty, tz, thrust)
            feedback((tx, ty, tz), res.tau_N_m)
            return res

        core.alloc.allocate = allocate_with_feedback
    return core


def _fly(law: str, plant: PlantSetup, estimator: str, events=()):
    vs = VehicleSetup(events=tuple(events), estimator=estimator, law=law)
    return fly(plant, vs, truth_interval_us=1000 if estimator == "truth" else None,
               core=_core(vs))


PULSES = (RollPulses(1_500_000, R(20.0), 350_000, 2, 1_000_000, True),)


@pytest.fixture(scope="module")
def nominal():
    ps = PlantSetup(duration_s=4.5, seed=3)
    return {law: _fly(law, ps, "filter", PULSES) for law in ("paper", "px4", "lee")}


@pytest.mark.parametrize("law", ["px4", "lee"])
def test_nominal_pulses_within_10_percent_overshoot(nominal, law):
    # GIVEN the paper's 20° alternating pulses on the PyBullet plant, complementary filter
    f = nominal[law]
    assert f.core.law.name == law
    steps = roll_steps(f, 1.0, 4.5)
    # THEN 4 steps, each with at most 10 % overshoot and 90 % rise within 0.25 s, on the
    # true roll and on the estimate the law flies
    assert len(steps) == 4
    for source in ("true_", "est_"):
        for s in roll_steps(f, 1.0, 4.5, source=source):
            assert s.overshoot_pct <= 10.0, (law, source, s)
            assert s.rise_s <= 0.25, (law, source, s)


@pytest.mark.parametrize("law", ["px4", "lee"])
def test_nominal_hover_holds_the_estimate_level(nominal, law):
    # THEN before the pulses the estimate is held level within 0.3°
    f = nominal[law]
    for axis in ("roll", "pitch"):
        assert abs(mean_over(f, f"est_{axis}_deg", 0.5, 1.5)) <= 0.3


def test_lee_flies_like_the_papers_baseline(nominal):
    # THEN at matched bandwidth Lee's law and the paper's baseline (adaptation off) fly the
    # same true roll to within 0.3° over the whole flight (same seed, same noise)
    assert np.max(np.abs(nominal["lee"]["true_roll_deg"]
                         - nominal["paper"]["true_roll_deg"])) < 0.3


@pytest.fixture(scope="module")
def payload():
    ps = PlantSetup(duration_s=6.0, seed=2,
                    events=(AttachPayload(1_000_000, PAYLOAD_KG, PAYLOAD_AT),))
    return {law: _fly(law, ps, "truth") for law in ("px4", "lee")}


def test_px4_integrator_removes_the_payload_offset(payload):
    # GIVEN 80 g attached at the front-right arm tip at 1 s (about 0.097 N m on roll and
    # pitch), the truth estimator
    f = payload["px4"]
    # THEN the offset first appears (> 1° half a second later), then the rate integrators
    # remove it: below 0.1° four seconds after the attach
    assert abs(mean_over(f, "true_roll_deg", 1.4, 1.6)) > 1.0
    for axis in ("roll", "pitch"):
        assert abs(mean_over(f, f"true_{axis}_deg", 5.0, 6.0)) < 0.1


def test_lee_holds_the_static_payload_offset(payload):
    # GIVEN the same payload: Lee's law has no integral action
    f = payload["lee"]
    # THEN it holds the offset where k_R e_R balances the payload moment m_p g r:
    # e_R ≈ θ per axis = m_p g r / (J ω_n²), within 5 %
    g = 9.80665
    expected = math.degrees(PAYLOAD_KG * g * PAYLOAD_AT[0] / (6.5e-3 * 12.25 ** 2))
    roll = mean_over(f, "true_roll_deg", 4.0, 6.0)
    pitch = mean_over(f, "true_pitch_deg", 4.0, 6.0)
    assert roll == pytest.approx(expected, rel=0.05)
    assert -pitch == pytest.approx(expected, rel=0.05)


# -- parameters --------------------------------------------------------------------------
@pytest.fixture
def merged_params(monkeypatch):
    """The flight core's table with the peers' specs appended (as proposed for
    controller/core/parameters.py), unless they are there already; the peer factories registered."""
    from controller.core import parameters

    names = {s.name for s in parameters.PARAM_SPECS}
    extra = tuple(s for s in PX4_PARAM_SPECS + LEE_PARAM_SPECS if s.name not in names)
    monkeypatch.setattr(parameters, "PARAM_SPECS", parameters.PARAM_SPECS + extra)
    # the factories stay registered for the whole test (params_changed rebuilds the law)
    monkeypatch.setitem(flight_core.LAW_FACTORIES, "px4", _px4_law)
    monkeypatch.setitem(flight_core.LAW_FACTORIES, "lee", _lee_law)


def test_mission_parameters_reach_the_px4_law(merged_params):
    # GIVEN a mission's [controller] table with PX4 gains (names matched without case)
    vs = VehicleSetup(law="px4", param_overrides={"px4_roll_p": 4.0, "PX4_YAW_WEIGHT": 0.5,
                                                  "PX4_TQ_NORM": 0, "PX4_RR_I": 0.1})
    core = _core(vs)
    law = core.law
    # THEN the cascade flies them: K_x, K_z / w, the authority unit, the roll I
    assert law.attitude.kx == 4.0 and law.attitude.kz == pytest.approx(2.8 / 0.5)
    assert law.torque_unit == pytest.approx((0.968, 0.968, 0.191), abs=1e-3)
    assert law.rate.i == (0.1, 0.2, 0.1)
    # WHEN a parameter is set in flight (MAVLink PARAM_SET)  THEN the law is retuned
    core.params.set("PX4_PITCH_P", 5.5)
    core.params_changed()
    assert core.law.attitude.ky == 5.5


def test_mission_parameters_reach_the_lee_law(merged_params):
    vs = VehicleSetup(law="lee", param_overrides={"LEE_WN": 10.0, "LEE_ZETA": 0.9})
    law = _core(vs).law
    # THEN k_R = J_D ω_n², k_Ω = 2ζω_n J_D with the mission's values
    jx = vs.design.inertia_kg_m2[0]
    assert law.k_R[0] == pytest.approx(jx * 100.0) and law.k_W[0] == pytest.approx(jx * 18.0)


def test_peer_parameters_fit_beside_the_flight_core_table():
    # GIVEN the flight core's table and the peers' specs (unless already merged into it)
    names = {s.name for s in PARAM_SPECS}
    extra = [s for s in PX4_PARAM_SPECS + LEE_PARAM_SPECS if s.name not in names]
    # THEN one table holds them all: unique names of at most 16 characters
    table = ParamTable(PARAM_SPECS + tuple(extra))
    assert len(table) == len(names) + len(extra)
    for s in PX4_PARAM_SPECS + LEE_PARAM_SPECS:
        assert len(s.name) <= MAX_NAME_LEN and s.name == s.name.upper()
        assert table.spec(s.name) == s  # merged ones too: the same spec, not a copy
    assert {"px4", "lee"} <= set(LAWS)
