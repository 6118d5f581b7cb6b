"""Design parameters, the parameter table and the vehicle setup: validation and defaults."""

from __future__ import annotations

import pytest

from controller.core.parameters import PARAM_SPECS, make_param_table
from controller.core.setup import SetupError, VehicleSetup
from controller.law.estimator import EstimatorGains
from controller.law.height import HeightGains
from controller.law.mrac import MracGains
from controller.law.param_table import MAX_NAME_LEN
from controller.law.params import DesignError, DesignParams, rotor_geometry


def test_design_defaults_are_the_reference_vehicle():
    # GIVEN the defaults  THEN they are DESIGN §5's vehicle and Λ_D = J_D⁻¹, Θ_D of (27)
    d = DesignParams()
    assert d.mass_kg == 0.8 and d.inertia_kg_m2 == (6.5e-3, 6.5e-3, 1.2e-2)
    assert d.lambda_D == pytest.approx((1 / 6.5e-3, 1 / 6.5e-3, 1 / 1.2e-2))
    assert d.theta_D == pytest.approx(((1.2e-2 - 6.5e-3) / 6.5e-3, -(1.2e-2 - 6.5e-3) / 6.5e-3,
                                       0.0))
    assert 4 * d.thrust_max_N / d.weight_N == pytest.approx(1.99, abs=0.01)


def test_design_from_mapping_takes_the_rough_design():
    # GIVEN the paper's rough design table  WHEN read  THEN J_D and c_f,D are taken
    d = DesignParams.from_mapping({"inertia_kg_m2": [3.9e-3, 3.9e-3, 7.2e-3],
                                   "thrust_coefficient_N_s2": 7.241e-6}, source="m.toml")
    assert d.inertia_kg_m2 == (3.9e-3, 3.9e-3, 7.2e-3)
    assert d.thrust_coefficient_N_s2 == 7.241e-6


@pytest.mark.parametrize("mapping, words", [
    ({"mass": 1.0}, ["m.toml [design]", "mass", "unknown key", "mass_kg"]),
    ({"mass_kg": -1.0}, ["mass_kg = -1.0", "allowed range"]),
    ({"inertia_kg_m2": [1e-3, 1e-3]}, ["inertia_kg_m2", "3 numbers"]),
    ({"inertia_kg_m2": [1e-3, 1e-3, 5e-3]}, ["triangle inequality"]),
    ({"rotor_speed_min_rad_s": 50.0}, ["rotor_speed_min_rad_s = 50.0", "ESC range"]),
    ({"thrust_coefficient_N_s2": 1e-6}, ["does not lift the weight"]),
    ({"motor_time_constant_s": "fast"}, ["motor_time_constant_s", "must be a number"]),
])
def test_design_errors_name_key_value_and_range(mapping, words):
    # GIVEN a bad [design] table  WHEN read  THEN the error names file, key, value and rule
    with pytest.raises(DesignError) as err:
        DesignParams.from_mapping(mapping, source="m.toml [design]")
    for w in words:
        assert w in str(err.value)


def test_unknown_geometry_is_refused():
    with pytest.raises(DesignError, match="px4_quad_x"):
        rotor_geometry("hexa", 0.175)


def test_parameter_names_fit_mavlink_and_are_unique():
    # GIVEN the table  THEN names have <= 16 characters, are unique and upper case, and each
    # has a unit and a description
    names = [s.name for s in PARAM_SPECS]
    assert len(names) == len(set(names))
    for s in PARAM_SPECS:
        assert len(s.name) <= MAX_NAME_LEN and s.name == s.name.upper()
        assert s.unit and s.description
    assert {"ATT_W0", "ATT_D", "ATT_KQ", "ATT_KW", "MRAC_KE", "MRAC_G_THETA", "ADAPTIVE",
            "EST_KP", "EST_KI"} <= set(names)


def test_module_defaults_equal_the_table_defaults():
    # GIVEN the gain records' own defaults  THEN they equal the table's (one source of truth)
    p = make_param_table().get
    assert MracGains() == MracGains(
        p("MRAC_KE"), p("MRAC_G_THETA"), p("MRAC_G_LAMBDA"), p("MRAC_G_TAU"),
        p("MRAC_S_THETA"), p("MRAC_S_LAMBDA"), p("MRAC_S_TAU"), p("MRAC_KF"),
        p("MRAC_TH_MAX"), p("MRAC_L_MIN"), p("MRAC_L_MAX"), p("MRAC_TAUD_MAX"),
        p("MRAC_PROJ_EPS"))
    assert EstimatorGains() == EstimatorGains(
        p("EST_KP"), p("EST_KI"), p("EST_KMAG"), p("EST_BIAS_MAX"), p("EST_ACC_GATE"),
        p("EST_TILT_GATE"), p("EST_VEL_W"), p("EST_MAG_DECL"), p("EST_HGT_W"),
        p("EST_GND_ALT"))
    assert HeightGains() == HeightGains(p("HGT_KP"), p("HGT_KD"), p("HGT_KI"),
                                        p("HGT_I_MAX"), p("HGT_ACC_MAX"), p("HGT_V_MAX"),
                                        p("HGT_COS_MIN"), p("HGT_KAPPA_TAU"))


@pytest.mark.parametrize("kwargs, words", [
    ({"estimator": "ekf"}, ["estimator", "'filter'", "'truth'"]),
    ({"geometry": "hexa"}, ["geometry", "px4_quad_x"]),
    ({"rate_hz": 333}, ["rate_hz = 333", "whole"]),
    ({"law": "pid"}, ["law = 'pid'", "'paper'"]),
    ({"param_overrides": {"ATT_KQ": -1.0}}, ["ATT_KQ", "-1.0", "outside the allowed range"]),
    ({"param_overrides": {"NOPE": 1.0}}, ["unknown parameter 'NOPE'"]),
])
def test_vehicle_setup_errors_name_the_field(kwargs, words):
    # GIVEN a bad setup  WHEN built  THEN the error says which field and what is allowed
    with pytest.raises(SetupError) as err:
        VehicleSetup(**kwargs)
    for w in words:
        assert w in str(err.value)


def test_parameter_overrides_are_matched_without_case():
    # GIVEN a mission-style lower-case key  WHEN a setup is built  THEN it is accepted
    s = VehicleSetup(param_overrides={"adaptive": 1, "att_kq": 200.0})
    t = make_param_table()
    t.update(s.param_overrides)
    assert t.get("ADAPTIVE") == 1 and t.get("ATT_KQ") == 200.0
