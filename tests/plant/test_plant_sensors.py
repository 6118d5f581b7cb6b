"""Sensor models against their definitions: σ_d = N/sqrt(Δt), random walk variance N_b² t,
ISA pressure, Earth field rotation, PX4's map projection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.model import frames
from plant.model.baro import Baro, isa_altitude_m, isa_pressure_Pa, isa_temperature_degC
from plant.model.gps import EARTH_RADIUS_M, Gps, project, reproject
from plant.model.imu import Imu
from plant.model.mag import Mag, earth_field_N_gauss
from plant.model.params import SensorParams

REST = ((0.0, 0.0, -9.80665), (0.0, 0.0, 0.0))


@pytest.mark.parametrize("rate_hz", [1000, 250])
def test_imu_white_noise_follows_the_density(rate_hz):
    # GIVEN an IMU without biases sampled at rate_hz WHEN 4000 samples are taken at rest
    # THEN the per-axis standard deviation is N/sqrt(Δt) within 10 %
    p = SensorParams(gyro_bias_turn_on_rad_s=0.0, gyro_bias_random_walk_rad_s2_sqrtHz=0.0,
                     accel_bias_turn_on_m_s2=0.0)
    dt = 1.0 / rate_hz
    imu = Imu(p, dt, np.random.default_rng(5))
    samples = np.array([sum(imu.sample(*REST), ()) for _ in range(4000)])
    std = samples.std(axis=0)
    assert np.allclose(std[:3], 1e-3 / math.sqrt(dt), rtol=0.1)
    assert np.allclose(std[3:], 7e-5 / math.sqrt(dt), rtol=0.1)


def test_gyro_bias_random_walk_grows_as_configured():
    # GIVEN 300 IMUs (seeds) with a 3.9e-5 rad/s²/√Hz random walk WHEN each runs 1 s at 1 kHz
    # THEN the variance of the bias change across them is N_b² t within 15 %
    p = SensorParams()
    changes = []
    for seed in range(300):
        imu = Imu(p, 1e-3, np.random.default_rng(seed))
        b0 = imu.gyro_bias_rad_s
        for _ in range(1000):
            imu.sample(*REST)
        changes.extend(np.subtract(imu.gyro_bias_rad_s, b0))
    assert np.var(changes) == pytest.approx((3.9e-5) ** 2 * 1.0, rel=0.15)


def test_turn_on_bias_has_the_configured_spread():
    # GIVEN 400 IMUs WHEN their turn-on gyro biases are read THEN σ ≈ 0.0087 rad/s (10 %)
    biases = [Imu(SensorParams(), 1e-3, np.random.default_rng(s)).gyro_bias_rad_s
              for s in range(400)]
    assert np.std(biases) == pytest.approx(0.0087, rel=0.1)


def test_imu_saturates_at_its_range():
    # GIVEN a 40 g specific force and 50 rad/s WHEN sampled THEN clipped at ±16 g, ±2000 °/s
    p = SensorParams()
    imu = Imu(p, 1e-3, np.random.default_rng(0))
    accel, gyro = imu.sample((400.0, 0.0, 0.0), (0.0, -50.0, 0.0))
    assert accel[0] == p.accel_range_m_s2 and gyro[1] == -p.gyro_range_rad_s


def test_isa_pressure_reference_values():
    # GIVEN the ISA troposphere WHEN evaluated THEN p(0) = 101325 Pa, p(1000 m) = 89875 Pa,
    # T(1000 m) = 8.5 °C, and the altitude inverts the pressure
    assert isa_pressure_Pa(0.0) == 101325.0
    assert isa_pressure_Pa(1000.0) == pytest.approx(89874.6, abs=1.0)
    assert isa_temperature_degC(1000.0) == pytest.approx(8.5, abs=1e-9)
    assert isa_altitude_m(isa_pressure_Pa(488.0)) == pytest.approx(488.0, abs=1e-9)


def test_baro_noise_is_the_configured_rms():
    # GIVEN 1 Pa RMS WHEN 3000 samples at a fixed altitude THEN std ≈ 1 Pa (10 %), in hPa
    baro = Baro(SensorParams(), np.random.default_rng(1))
    hpa = np.array([baro.sample(0.0, 488.0)[0] for _ in range(3000)])
    assert hpa.mean() == pytest.approx(isa_pressure_Pa(488.0) / 100.0, abs=0.01)
    assert (hpa * 100.0).std() == pytest.approx(1.0, rel=0.1)


def test_mag_reads_the_earth_field_rotated_into_the_body():
    # GIVEN a noise-free magnetometer WHEN level facing north, then east THEN it reads B_N,
    # then B_N rotated by −90° about down (north component now on −y)
    p = SensorParams(mag_noise_density_gauss_sqrtHz=0.0)
    mag = Mag(p, np.random.default_rng(0))
    b = earth_field_N_gauss(0.4824, 3.406, 63.157)
    assert math.hypot(*b) == pytest.approx(0.4824, rel=1e-12)
    assert math.degrees(math.atan2(b[2], math.hypot(b[0], b[1]))) == pytest.approx(63.157)
    assert mag.sample((1.0, 0.0, 0.0, 0.0)) == pytest.approx(b, abs=1e-15)
    east = frames.quat_from_euler_zyx(0.0, 0.0, math.pi / 2)
    assert mag.sample(east) == pytest.approx((b[1], -b[0], b[2]), abs=1e-15)


def test_map_projection_is_pxs_azimuthal_equidistant():
    # GIVEN 1000 m north of the home WHEN reprojected THEN Δlat = 1000 m / R (R = 6371 km),
    # and project() inverts reproject() to a micrometre
    lat0, lon0 = 47.397742, 8.545594
    lat, lon = reproject(1000.0, 0.0, lat0, lon0)
    assert lat - lat0 == pytest.approx(math.degrees(1000.0 / EARTH_RADIUS_M), rel=1e-9)
    assert lon == pytest.approx(lon0, abs=1e-12)
    for n, e in ((123.4, -567.8), (-2000.0, 3000.0)):
        assert project(*reproject(n, e, lat0, lon0), lat0, lon0) == pytest.approx(
            (n, e), abs=1e-6
        )


def test_gps_error_is_a_slow_bias_plus_filtered_noise():
    # GIVEN the GPS model (bias σ_b, τ_b = 3600 s; noise σ, τ = 0.4 s) WHEN 200 receivers
    # (seeds) each take 600 fixes (60 s at 10 Hz) of one position THEN across receivers the
    # error has σ = sqrt(σ_b² + σ²) (the reported eph/epv); within one receiver consecutive
    # fixes differ by the filtered noise only, and the altitude drifts over the minute by the
    # bias walk σ_b sqrt(2 (1 − exp(−60 s/τ_b))) plus the noise (20 %)
    p = SensorParams()
    first, drift, step = [], [], []
    for seed in range(200):
        gps = Gps(p, np.random.default_rng(seed))
        fixes = [gps.sample((10.0, -5.0, -2.0), (1.0, 0.0, 0.0)) for _ in range(600)]
        alt = np.array([f.alt_m for f in fixes])
        ne = project(fixes[0].lat_deg, fixes[0].lon_deg, p.home_lat_deg, p.home_lon_deg)
        first.append((ne[0] - 10.0, ne[1] + 5.0, alt[0] - 490.0))
        drift.append(alt[-1] - alt[0])
        step.append(alt[1] - alt[0])
    first = np.array(first)
    sv = math.hypot(p.gps_bias_vertical_m, p.gps_vertical_noise_m)
    sh = math.hypot(p.gps_bias_horizontal_m, p.gps_horizontal_noise_m)
    assert first.std(axis=0) == pytest.approx((sh, sh, sv), rel=0.2)
    assert fixes[0].eph_m == pytest.approx(sh) and fixes[0].epv_m == pytest.approx(sv)
    a = math.exp(-0.1 / p.gps_noise_time_s)
    assert np.std(step) == pytest.approx(p.gps_vertical_noise_m * math.sqrt(2 * (1 - a)),
                                         rel=0.2)
    walk = p.gps_bias_vertical_m * math.sqrt(2 * (1 - math.exp(-60.0 / p.gps_bias_time_s)))
    assert np.std(drift) == pytest.approx(math.hypot(walk, p.gps_vertical_noise_m * 2**0.5),
                                          rel=0.2)
    assert fixes[0].satellites == 10

