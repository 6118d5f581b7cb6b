"""Parameters: DESIGN §5 defaults, mission-file overrides and errors that name key, value and
range; the geometry profiles against the paper's M (13) and PX4's quad-X order."""

from __future__ import annotations

import math

import pytest

from plant.model.params import (
    GEOMETRIES,
    ParamError,
    SensorParams,
    VehicleParams,
    geometry_profile,
)


def test_defaults_are_the_reference_vehicle_of_design_5():
    # GIVEN the defaults WHEN read THEN they are DESIGN §5's table
    v = VehicleParams()
    assert v.mass_kg == 0.80
    assert v.inertia_kg_m2 == (6.5e-3, 6.5e-3, 1.2e-2)
    assert v.rotor_offset_m == pytest.approx(0.175 / math.sqrt(2.0), abs=1e-4)
    assert (v.thrust_coefficient_N_s2_rad2, v.moment_coefficient_m) == (5.57e-6, 0.0244)
    assert (v.esc_gain_rad_s, v.esc_offset_rad_s) == (738.0, 100.0)
    assert (v.rotor_speed_min_rad_s, v.rotor_speed_max_rad_s) == (100.0, 838.0)
    assert v.motor_time_constant_s == 0.05
    s = SensorParams()
    assert (s.gyro_noise_density_rad_s_sqrtHz, s.gyro_bias_turn_on_rad_s) == (7e-5, 0.0087)
    assert s.gyro_bias_random_walk_rad_s2_sqrtHz == 3.9e-5
    assert (s.accel_noise_density_m_s2_sqrtHz, s.accel_bias_turn_on_m_s2) == (1e-3, 0.05)
    assert (s.baro_noise_Pa, s.baro_rate_hz, s.mag_rate_hz, s.gps_rate_hz) == (1.0, 50, 100, 10)


def test_thrust_to_weight_is_about_two():
    # GIVEN the defaults WHEN the maximum thrust is compared with the weight THEN T/W ≈ 1.99
    v = VehicleParams()
    t_max = 4 * v.thrust_coefficient_N_s2_rad2 * v.rotor_speed_max_rad_s**2
    assert t_max / (v.mass_kg * v.gravity_m_s2) == pytest.approx(1.99, abs=0.01)


def test_from_mapping_overrides_and_turns_lists_into_tuples():
    # GIVEN a [vehicle] table as TOML gives it WHEN loaded THEN the values are taken, frozen
    v = VehicleParams.from_mapping(
        {"inertia_kg_m2": [5e-3, 5e-3, 1e-2], "mass_kg": 1}, source="m.toml [vehicle]"
    )
    assert v.inertia_kg_m2 == (5e-3, 5e-3, 1e-2)
    assert v.mass_kg == 1.0 and isinstance(v.mass_kg, float)
    assert v.thrust_coefficient_N_s2_rad2 == 5.57e-6
    hash(v)


def test_unknown_key_is_named_with_the_allowed_keys():
    # GIVEN a misspelt key WHEN loaded THEN the error names source, key and the allowed keys
    with pytest.raises(ParamError) as err:
        VehicleParams.from_mapping({"mass": 0.8}, source="m.toml [vehicle]")
    msg = str(err.value)
    assert "m.toml [vehicle]" in msg and "mass = 0.8" in msg and "mass_kg" in msg


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("mass_kg", -1.0, "[0.05, 50.0] kg"),
        ("motor_time_constant_s", 0.0, "[0.0001, 5.0] s"),
        ("inertia_kg_m2", [1e-3, 1e-3], "list of 3 numbers"),
        ("inertia_kg_m2", [1e-3, "x", 1e-3], "inertia_kg_m2[1]"),
        ("mass_kg", True, "expected a number"),
        ("mass_kg", math.nan, "outside the allowed range"),
    ],
)
def test_bad_value_is_named_with_its_range(key, value, fragment):
    # GIVEN a value out of range or of the wrong type WHEN loaded THEN key, value, range named
    with pytest.raises(ParamError) as err:
        VehicleParams.from_mapping({key: value}, source="m.toml [vehicle]")
    assert key in str(err.value) and fragment in str(err.value)


def test_inertia_that_no_rigid_body_has_is_refused():
    # GIVEN J_zz > J_xx + J_yy WHEN built THEN the triangle inequality is named
    with pytest.raises(ParamError, match="triangle inequality"):
        VehicleParams(inertia_kg_m2=(1e-3, 1e-3, 5e-3))


def test_vehicle_that_cannot_hover_is_refused():
    # GIVEN a mass whose hover speed exceeds the rotor limit WHEN built THEN it says so
    with pytest.raises(ParamError, match="cannot hover"):
        VehicleParams(mass_kg=3.0)


def test_sensor_table_is_validated_the_same_way():
    # GIVEN a [sensors] table with a negative density WHEN loaded THEN the key is named
    with pytest.raises(ParamError, match=r"gyro_noise_density_rad_s_sqrtHz = -1\.0"):
        SensorParams.from_mapping({"gyro_noise_density_rad_s_sqrtHz": -1.0}, source="s")
    assert SensorParams.from_mapping({"baro_rate_hz": 25}).baro_rate_hz == 25.0


def test_hover_speed_and_command_follow_the_esc_map():
    # GIVEN the defaults WHEN the hover trim is computed THEN ω_h = sqrt(m g/(4 c_f)) and
    # u_h = (ω_h − c_u0)/c_u1
    v = VehicleParams()
    w_h = math.sqrt(0.8 * 9.80665 / (4 * 5.57e-6))
    assert v.hover_rotor_speed_rad_s() == pytest.approx(w_h, rel=1e-12)
    assert v.hover_command() == pytest.approx((w_h - 100.0) / 738.0, rel=1e-12)


def test_paper_profile_is_the_printed_matrix_m_13():
    # GIVEN the paper profile WHEN its allocation matrix is built THEN it is M of eq. (13)
    l, cm = 0.1237, 0.0244
    m = geometry_profile("paper", l).allocation_matrix(cm)
    assert m == (
        (-l, -l, l, l),
        (-l, l, -l, l),
        (cm, -cm, -cm, cm),
        (1.0, 1.0, 1.0, 1.0),
    )


def test_px4_profile_is_quad_x_order_and_spin():
    # GIVEN the px4_quad_x profile THEN motors are 1 front-right, 2 rear-left, 3 front-left,
    # 4 rear-right, and 1, 2 (counter-clockwise from above) push the yaw along +b_z
    g = geometry_profile("px4_quad_x", 0.1)
    signs = [(math.copysign(1, x), math.copysign(1, y)) for x, y, _ in g.rotor_positions_B_m]
    assert signs == [(1, 1), (-1, -1), (1, -1), (-1, 1)]
    assert g.moment_signs == (1.0, 1.0, -1.0, -1.0)


def test_unknown_geometry_is_refused():
    # GIVEN a profile name that does not exist WHEN asked THEN the allowed names are listed
    with pytest.raises(ParamError) as err:
        geometry_profile("hexa", 0.1)
    assert all(name in str(err.value) for name in GEOMETRIES)
