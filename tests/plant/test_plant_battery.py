"""The battery model: electric power from the rotors, sag V = V_oc − R I, charge integration."""

from __future__ import annotations

import itertools
import math

import pytest

from plant.model.battery import Battery, BatteryParams, cell_ocv_V
from plant.model.params import VehicleParams
from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator

V = VehicleParams()


def _battery(**kw) -> Battery:
    return Battery(BatteryParams(**kw), V.moment_coefficient_m, V.thrust_coefficient_N_s2_rad2)


def test_hover_current_solves_the_power_balance_with_the_sag():
    # GIVEN a full 3S pack and four rotors at hover speed
    b = _battery()
    w = V.hover_rotor_speed_rad_s()
    # WHEN sampled
    s = b.step((w, w, w, w), 0.0)
    # THEN terminal voltage = V_oc − R I, and V I = shaft power / efficiency + avionics power
    p = b.params
    v_oc = 3 * 4.2
    assert s.voltage_V == pytest.approx(v_oc - p.internal_resistance_ohm * s.current_A)
    shaft_W = 4 * V.moment_coefficient_m * V.thrust_coefficient_N_s2_rad2 * w**3
    assert s.voltage_V * s.current_A == pytest.approx(
        shaft_W / p.efficiency + p.avionics_current_A * v_oc, rel=1e-9)
    # AND the hover draw is that of a 0.8 kg quadrotor (about 100-200 W)
    assert 100.0 < s.voltage_V * s.current_A < 200.0


def test_voltage_sags_under_load_by_r_times_the_current():
    b_idle, b_full = _battery(), _battery()
    idle = b_idle.step((V.esc_offset_rad_s,) * 4, 0.0)
    full = b_full.step((V.rotor_speed_max_rad_s,) * 4, 0.0)
    r = b_full.params.internal_resistance_ohm
    assert idle.voltage_V - full.voltage_V == pytest.approx(r * (full.current_A - idle.current_A))
    assert full.current_A > 3 * idle.current_A


def test_charge_used_is_the_integral_of_the_current():
    # GIVEN a pack drawing the hover current for 60 s in 0.1 s samples
    b = _battery()
    w = V.hover_rotor_speed_rad_s()
    first = b.step((w,) * 4, 0.0)
    for _ in range(600):
        last = b.step((w,) * 4, 0.1)
    # THEN the charge used is ∫ I dt (the current changes little as V_oc falls) ...
    assert last.consumed_mAh == pytest.approx(first.current_A * 60.0 / 3.6, rel=0.02)
    # ... and the state of charge and the open-circuit voltage fall with it
    assert last.soc == pytest.approx(1.0 - last.consumed_mAh / 2200.0)
    assert last.voltage_V < first.voltage_V


def test_open_circuit_voltage_is_monotonic_between_empty_and_full():
    vs = [cell_ocv_V(k / 100) for k in range(101)]
    assert vs[0] == 3.30 and vs[-1] == 4.20
    assert all(b > a for a, b in itertools.pairwise(vs))


@pytest.mark.parametrize("key, value", [("cells", 0), ("capacity_mAh", math.nan),
                                        ("efficiency", 1.5), ("cells", 2.5)])
def test_bad_battery_parameters_are_refused_naming_them(key, value):
    with pytest.raises(ValueError, match=key):
        BatteryParams(**{key: value})


def test_the_simulator_samples_the_battery_at_its_rate():
    # GIVEN a plant, WHEN 1 s of held boot ticks pass, THEN 10 battery samples come out
    sim = Simulator(PlantSetup())
    try:
        n = 0
        for _ in range(1000):
            sim.advance_held()
            n += sim.battery_sample is not None
    finally:
        sim.close()
    assert n == 10
