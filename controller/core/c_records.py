"""The C law's records as ctypes structures and numpy dtypes, mirroring ``firmware/law``'s
``records.h``, ``events.h`` and ``flight_core.h`` field for field; the conversions of the
Python records (design model, mission events) to them. Used by ``controller.core.c_law``.
"""

from __future__ import annotations

import ctypes as C

import numpy as np

from controller.law.events import AdaptationSwitch, AttitudeStep, HeightStep, RollPulses
from controller.law.params import DesignParams

F3 = C.c_float * 3
F4 = C.c_float * 4
N_CONTROLS = 16
LOG_N = 57
FC_OK = 0


class Sensor(C.Structure):
    _fields_ = [
        ("t_us", C.c_int64),
        ("accel_B_m_s2", F3),
        ("gyro_B_rad_s", F3),
        ("mag_B_gauss", F3),
        ("abs_pressure_hPa", C.c_float),
        ("diff_pressure_hPa", C.c_float),
        ("pressure_alt_m", C.c_float),
        ("temperature_degC", C.c_float),
        ("fields_updated", C.c_uint32),
    ]


class Gps(C.Structure):
    _fields_ = [("t_us", C.c_int64), ("vel_N_m_s", F3)]


class Truth(C.Structure):
    _fields_ = [
        ("t_us", C.c_int64),
        ("q_NB", F4),
        ("omega_B_rad_s", F3),
        ("alt_m", C.c_float),
        ("vel_N_m_s", F3),
    ]


class Actuator(C.Structure):
    _fields_ = [
        ("t_us", C.c_int64),
        ("controls", C.c_float * N_CONTROLS),
        ("mode", C.c_uint32),
        ("flags", C.c_uint32),
    ]


class Event(C.Structure):
    _fields_ = [
        ("kind", C.c_int32),
        ("t_us", C.c_int64),
        ("roll_rad", C.c_float),
        ("pitch_rad", C.c_float),
        ("yaw_rad", C.c_float),
        ("amplitude_rad", C.c_float),
        ("width_us", C.c_int64),
        ("count", C.c_int32),
        ("gap_us", C.c_int64),
        ("alternate", C.c_int32),
        ("enabled", C.c_int32),
        ("height_m", C.c_float),
    ]


class EvItem(C.Structure):
    _fields_ = [
        ("command", C.c_uint16),
        ("param1", C.c_float),
        ("param2", C.c_float),
        ("param3", C.c_float),
        ("param4", C.c_float),
        ("x", C.c_int32),
        ("y", C.c_int32),
        ("z", C.c_float),
    ]


class Offboard(C.Structure):
    _fields_ = [("t_us", C.c_int64), ("has_q", C.c_int), ("q_NB_sp", F4), ("has_rates", C.c_int),
                ("omega_B_sp_rad_s", F3), ("thrust", C.c_float)]


class Counters(C.Structure):
    _fields_ = [(n, C.c_uint32) for n in ("ticks", "bad_sensor_frames", "truth_stale_ticks",
                                          "non_increasing_time", "refused_gains")]


class Mode(C.Structure):
    _fields_ = [("main", C.c_uint8), ("sub", C.c_uint8)]


class Design(C.Structure):
    _fields_ = [
        ("mass_kg", C.c_float),
        ("inertia_kg_m2", F3),
        ("thrust_coefficient_N_s2", C.c_float),
        ("moment_coefficient_m", C.c_float),
        ("motor_time_constant_s", C.c_float),
        ("esc_gain_rad_s", C.c_float),
        ("esc_offset_rad_s", C.c_float),
        ("rotor_speed_min_rad_s", C.c_float),
        ("rotor_speed_max_rad_s", C.c_float),
        ("arm_length_m", C.c_float),
        ("gravity_m_s2", C.c_float),
    ]


class Config(C.Structure):
    _fields_ = [
        ("design", Design),
        ("geometry", C.c_int),
        ("estimator", C.c_int),
        ("rate_hz", C.c_int32),
        ("augment", C.c_int),
    ]


class Telemetry(C.Structure):
    _fields_ = [
        ("t_us", C.c_int64),
        ("armed", C.c_int),
        ("mode", Mode),
        ("hil_connected", C.c_int),
        ("has_estimate", C.c_int),
        ("q_NB", F4),
        ("omega_B_rad_s", F3),
        ("has_command", C.c_int),
        ("q_NB_cmd", F4),
        ("omega_B_cmd_rad_s", F3),
        ("thrust_cmd", C.c_float),
        ("has_sensor", C.c_int),
        ("accel_B_m_s2", F3),
        ("gyro_B_rad_s", F3),
        ("mag_B_gauss", F3),
        ("abs_pressure_hPa", C.c_float),
        ("temperature_degC", C.c_float),
        ("pressure_alt_m", C.c_float),
        ("has_height", C.c_int),
        ("height_m", C.c_float),
        ("vz_up_m_s", C.c_float),
        ("adaptive", C.c_int),
        ("theta_hat", F3),
        ("lambda_hat", F3),
        ("tau_d_hat", F3),
        ("landed", C.c_int),
        ("mission_current", C.c_int32),
        ("mission_count", C.c_int32),
    ]


class ParamSpecC(C.Structure):
    _fields_ = [
        ("name", C.c_char_p),
        ("default_value", C.c_float),
        ("min_value", C.c_float),
        ("max_value", C.c_float),
        ("kind", C.c_int),
        ("unit", C.c_char_p),
        ("description", C.c_char_p),
    ]


# numpy views of the same records, for whole streams in one call (fc_replay)
SENSOR_DTYPE = np.dtype(
    [
        ("t_us", "<i8"),
        ("accel", "<f4", 3),
        ("gyro", "<f4", 3),
        ("mag", "<f4", 3),
        ("p", "<f4"),
        ("dp", "<f4"),
        ("alt", "<f4"),
        ("temp", "<f4"),
        ("fields", "<u4"),
    ],
    align=True,
)
GPS_DTYPE = np.dtype([("t_us", "<i8"), ("vel", "<f4", 3)], align=True)
assert SENSOR_DTYPE.itemsize == C.sizeof(Sensor) and GPS_DTYPE.itemsize == C.sizeof(Gps)

EV_KIND = {AttitudeStep: 1, RollPulses: 2, AdaptationSwitch: 3, HeightStep: 4}
GEOMETRY = {"paper": 0, "px4_quad_x": 1}
ESTIMATOR = {"filter": 0, "truth": 1}
MODE_MISSION = Mode(4, 4)


def design_record(d: DesignParams) -> Design:
    return Design(
        d.mass_kg,
        F3(*d.inertia_kg_m2),
        d.thrust_coefficient_N_s2,
        d.moment_coefficient_m,
        d.motor_time_constant_s,
        d.esc_gain_rad_s,
        d.esc_offset_rad_s,
        d.rotor_speed_min_rad_s,
        d.rotor_speed_max_rad_s,
        d.arm_length_m,
        d.gravity_m_s2,
    )


def event_record(ev) -> Event:
    """A ``controller.law.events`` event as the C ``fc_event``."""
    e = Event()
    e.kind = EV_KIND[type(ev)]
    e.t_us = ev.t_us
    if isinstance(ev, AttitudeStep):
        e.roll_rad, e.pitch_rad, e.yaw_rad = ev.roll_rad, ev.pitch_rad, ev.yaw_rad
    elif isinstance(ev, RollPulses):
        e.amplitude_rad, e.width_us, e.count = ev.amplitude_rad, ev.width_us, ev.count
        e.gap_us, e.alternate = ev.gap_us, int(ev.alternate)
    elif isinstance(ev, AdaptationSwitch):
        e.enabled = int(ev.enabled)
    else:
        e.height_m = ev.height_m
    return e
