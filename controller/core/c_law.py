"""The C law (firmware/law) in-process: loading it and a ``FlightCore``-shaped wrapper (its
records as ctypes: ``controller.core.c_records``).

The host build of the firmware's law is a shared library (``firmware/build/libquadhil_law.so``,
``make -C firmware law``). This module loads it and mirrors its records (``records.h``,
``events.h``, ``flight_core.h``) so that the very sensor frames the Python flight core gets can
be stepped through the C one, tick by tick (the MIL-vs-SIL comparison, ``quadhil bench``).
Building is the caller's business (``missions.firmware_build``); this module only loads.

``CFlightCore(lib, setup)`` takes a ``VehicleSetup`` as ``controller.core.flight_core.FlightCore``
does (design model, geometry, estimator, tick rate, parameter overrides, mission events) and
offers the same calls: ``arm``, ``disarm``, ``set_adaptation``, ``set_gps``, ``step`` and
``log_row`` (the columns of ``VEHICLE_LOG_COLUMNS``), ``telemetry_record`` (the C struct).
"""

from __future__ import annotations

import ctypes as C
import os
from pathlib import Path

import numpy as np

from controller.core.c_records import (
    ESTIMATOR,
    FC_OK,
    GEOMETRY,
    GPS_DTYPE,
    LOG_N,
    MODE_MISSION,
    SENSOR_DTYPE,
    Actuator,
    Config,
    Counters,
    Event,
    EvItem,
    Gps,
    Mode,
    Offboard,
    ParamSpecC,
    Sensor,
    Telemetry,
    Truth,
    design_record,
    event_record,
)
from controller.core.parameters import PARAM_SPECS
from controller.core.setup import VehicleSetup
from controller.core.vehicle_api import CoreCounters

LIB_NAME = "libquadhil_law.so"
DEFAULT_LIB = Path(__file__).resolve().parents[2] / "firmware" / "build" / LIB_NAME


def _proto(lib: C.CDLL, name: str, res, *args) -> None:
    fn = getattr(lib, name)
    fn.restype = res
    fn.argtypes = list(args)


def load(path: str | os.PathLike | None = None) -> C.CDLL:
    """The shared library at ``path`` (default: the firmware's host build) with its
    flight-core prototypes set; raises OSError naming the file when it is missing."""
    p = Path(path) if path is not None else DEFAULT_LIB
    if not p.exists():
        raise OSError(f"{p}: no such library (build it: make -C firmware law)")
    lib = C.CDLL(str(p))
    vp = C.c_void_p
    _proto(lib, "fc_core_size", C.c_uint32)
    _proto(lib, "fc_config_defaults", None, C.POINTER(Config))
    _proto(lib, "fc_init", C.c_int, vp, C.POINTER(Config))
    _proto(lib, "fc_step", C.c_int, vp, C.POINTER(Sensor), C.POINTER(Truth), C.POINTER(Actuator))
    _proto(lib, "fc_set_gps", None, vp, C.POINTER(Gps))
    _proto(lib, "fc_replay", C.c_int32, vp, vp, vp, vp, C.c_int32, vp, vp, vp)
    _proto(lib, "fc_arm", C.c_int, vp)
    _proto(lib, "fc_disarm", C.c_int, vp)
    _proto(lib, "fc_set_adaptation", C.c_int, vp, C.c_int)
    _proto(lib, "fc_set_mode", C.c_int, vp, Mode)
    _proto(lib, "fc_set_offboard_setpoint", C.c_int, vp, C.POINTER(Offboard))
    _proto(lib, "fc_mission_load", C.c_int, vp, C.POINTER(Event), C.c_int32)
    _proto(lib, "fc_mission_pop_reached", C.c_int32, vp, C.POINTER(C.c_int32), C.c_int32)
    _proto(lib, "fc_param_get", C.c_float, vp, C.c_int)
    _proto(lib, "fc_param_set", C.c_int, vp, C.c_int, C.c_float, C.POINTER(C.c_float))
    _proto(lib, "fc_get_telemetry", None, vp, C.POINTER(Telemetry))
    _proto(lib, "fc_get_counters", C.POINTER(Counters), vp)
    _proto(
        lib,
        "fc_log_row",
        None,
        vp,
        C.POINTER(C.c_int64),
        C.POINTER(C.c_int64),
        C.POINTER(C.c_float),
    )
    _proto(lib, "fc_log_column", C.c_char_p, C.c_int)
    _proto(lib, "fc_error_text", C.c_char_p, vp)
    _proto(lib, "param_spec_at", C.POINTER(ParamSpecC), C.c_int)
    _proto(lib, "param_index", C.c_int, C.c_char_p)
    _proto(lib, "ev_decode", C.c_int, C.POINTER(EvItem), C.POINTER(Event))
    _proto(lib, "ev_encode", C.c_int, C.POINTER(Event), C.POINTER(EvItem))
    return lib


class Stream:
    """A sensor stream as the C records: ``frames`` (SensorFrames) and ``gps`` (per tick a
    GpsFrame to hand over before it, or None) as numpy arrays of fc_sensor / fc_gps."""

    def __init__(self, frames, gps) -> None:
        self.n = len(frames)
        self.sensors = np.array(
            [
                (f.t_us, f.accel_B_m_s2, f.gyro_B_rad_s, f.mag_B_gauss, f.abs_pressure_hPa,
                 f.diff_pressure_hPa, f.pressure_alt_m, f.temperature_degC,
                 f.fields_updated & 0xFFFFFFFF)
                for f in frames
            ],
            dtype=SENSOR_DTYPE,
        )  # fmt: skip
        self.gps = np.zeros(self.n, dtype=GPS_DTYPE)
        self.has_gps = np.zeros(self.n, dtype=np.uint8)
        for k, fix in enumerate(gps):
            if fix is not None:
                self.gps[k] = (fix.t_us, fix.vel_N_m_s)
                self.has_gps[k] = 1


class CFlightCore:
    """The C flight core behind the calls of ``controller.core.flight_core.FlightCore``.

    lib : from ``load()``; setup : the VehicleSetup (law "paper" only: the C law mirrors the
    paper's controller, not the PX4 / Lee peers).
    """

    def __init__(self, lib: C.CDLL, setup: VehicleSetup, *, augment: bool = True) -> None:
        if setup.law != "paper":
            raise ValueError(f"the C law mirrors the paper's law only, not {setup.law!r}")
        self.lib = lib
        self._buf = C.create_string_buffer(lib.fc_core_size())
        self.core = C.cast(self._buf, C.c_void_p)
        cfg = Config()
        lib.fc_config_defaults(C.byref(cfg))
        cfg.design = design_record(setup.design)
        cfg.geometry = GEOMETRY[setup.geometry]
        cfg.estimator = ESTIMATOR[setup.estimator]
        cfg.rate_hz = setup.rate_hz
        cfg.augment = int(augment)
        rc = lib.fc_init(self.core, C.byref(cfg))
        if rc != FC_OK:
            raise ValueError(f"fc_init refused ({rc}): {lib.fc_error_text(self.core).decode()}")
        names = [s.name for s in PARAM_SPECS]
        for key, value in setup.param_overrides.items():
            self.set_param(names.index(key.upper()), value)
        if setup.events:
            evs = (Event * len(setup.events))(*[event_record(e) for e in setup.events])
            if lib.fc_mission_load(self.core, evs, len(setup.events)) != FC_OK:
                raise ValueError(f"mission refused: {lib.fc_error_text(self.core).decode()}")
            lib.fc_set_mode(self.core, MODE_MISSION)
        self._sensor = Sensor()
        self._truth = Truth()
        self._gps = Gps()
        self._act = Actuator()
        self._t = C.c_int64()
        self._mt = C.c_int64()
        self._row = (C.c_float * LOG_N)()
        self._last_gps_t: int | None = None

    def set_param(self, index: int, value: float) -> float:
        stored = C.c_float()
        if self.lib.fc_param_set(self.core, index, float(value), C.byref(stored)) != FC_OK:
            raise ValueError(
                f"parameter {PARAM_SPECS[index].name} = {value!r} refused: "
                f"{self.lib.fc_error_text(self.core).decode()}"
            )
        return stored.value

    def arm(self) -> int:
        return self.lib.fc_arm(self.core)

    def disarm(self) -> int:
        return self.lib.fc_disarm(self.core)

    def set_adaptation(self, enabled: bool) -> int:
        return self.lib.fc_set_adaptation(self.core, int(enabled))

    def set_mode(self, mode) -> int:
        """A ``controller.core.vehicle_api.FlightMode``; FC_OK or the refusal code."""
        return self.lib.fc_set_mode(self.core, Mode(mode.main, mode.sub))

    def set_offboard_setpoint(self, sp) -> int:
        """A ``controller.core.vehicle_api.OffboardSetpoint``."""
        rec = Offboard(t_us=sp.t_us, thrust=sp.thrust)
        if sp.q_NB_sp is not None:
            rec.has_q, rec.q_NB_sp[:] = 1, sp.q_NB_sp
        if sp.omega_B_sp_rad_s is not None:
            rec.has_rates, rec.omega_B_sp_rad_s[:] = 1, sp.omega_B_sp_rad_s
        return self.lib.fc_set_offboard_setpoint(self.core, C.byref(rec))

    def set_gps(self, gps) -> None:
        """A ``GpsFrame`` (repeats of the same fix are passed on too: the C filter ignores
        them, as the Python one does)."""
        g = self._gps
        g.t_us = gps.t_us
        v = gps.vel_N_m_s
        g.vel_N_m_s[0], g.vel_N_m_s[1], g.vel_N_m_s[2] = v[0], v[1], v[2]
        self.lib.fc_set_gps(self.core, C.byref(g))

    def step(self, sensor, truth=None) -> tuple[float, ...]:
        """One tick with a ``SensorFrame`` (and ``GroundTruthFrame``); the 16 controls."""
        s = self._sensor
        s.t_us = sensor.t_us
        a, w, m = sensor.accel_B_m_s2, sensor.gyro_B_rad_s, sensor.mag_B_gauss
        s.accel_B_m_s2[0], s.accel_B_m_s2[1], s.accel_B_m_s2[2] = a[0], a[1], a[2]
        s.gyro_B_rad_s[0], s.gyro_B_rad_s[1], s.gyro_B_rad_s[2] = w[0], w[1], w[2]
        s.mag_B_gauss[0], s.mag_B_gauss[1], s.mag_B_gauss[2] = m[0], m[1], m[2]
        s.abs_pressure_hPa = sensor.abs_pressure_hPa
        s.diff_pressure_hPa = sensor.diff_pressure_hPa
        s.pressure_alt_m = sensor.pressure_alt_m
        s.temperature_degC = sensor.temperature_degC
        s.fields_updated = sensor.fields_updated & 0xFFFFFFFF
        tp = None
        if truth is not None:
            tp = self._truth
            tp.t_us = truth.t_us
            tp.q_NB[:] = truth.q_NB
            tp.omega_B_rad_s[:] = truth.omega_B_rad_s
            tp.alt_m = truth.alt_m
            tp.vel_N_m_s[:] = truth.vel_N_m_s
        rc = self.lib.fc_step(
            self.core, C.byref(s), tp if tp is None else C.byref(tp), C.byref(self._act)
        )
        if rc != FC_OK:
            raise ValueError(
                f"fc_step at {sensor.t_us} µs: {self.lib.fc_error_text(self.core).decode()}"
            )
        return tuple(self._act.controls)

    def replay(self, frames, gps) -> np.ndarray:
        """Step ``frames`` (SensorFrames, in order) in one C call, ``gps[k]`` (a GpsFrame or
        None) handed over before frame k; the log rows of every tick, shape (n, 2 + 57), as
        ``log_row`` gives them (float64 of the float32 values)."""
        stream = Stream(frames, gps)
        times = np.zeros((stream.n, 2), dtype=np.int64)
        values = np.zeros((stream.n, LOG_N), dtype=np.float32)
        self.replay_stream(stream, 0, stream.n, times, values)
        return np.hstack([times.astype(float), values.astype(float)])

    def replay_stream(self, stream: Stream, start: int, n: int, times=None, values=None) -> None:
        """Step ticks start .. start + n of a ``Stream`` in one C call (``times`` (n, 2) int64
        and ``values`` (n, 57) float32 arrays receive the log rows when given)."""
        done = self.lib.fc_replay(
            self.core,
            stream.sensors[start:].ctypes.data,
            stream.gps[start:].ctypes.data,
            stream.has_gps[start:].ctypes.data,
            n,
            None,
            None if times is None else times.ctypes.data,
            None if values is None else values.ctypes.data,
        )
        if done != n:
            raise ValueError(
                f"fc_replay stopped at tick {start + done}: "
                f"{self.lib.fc_error_text(self.core).decode()}"
            )

    def log_row(self) -> tuple:
        """The last tick's row of ``VEHICLE_LOG_COLUMNS`` (float32 values; NaN where the
        Python row has NaN)."""
        self.lib.fc_log_row(self.core, C.byref(self._t), C.byref(self._mt), self._row)
        return (self._t.value, self._mt.value, *self._row)

    def counters(self) -> CoreCounters:
        """The core's counters, as ``FlightCore.counters``."""
        c = self.lib.fc_get_counters(self.core).contents
        return CoreCounters(**{name: getattr(c, name) for name, _ in Counters._fields_})

    def pop_reached(self) -> list[int]:
        """Indices of the mission items run since the last call."""
        out = (C.c_int32 * 256)()
        n = self.lib.fc_mission_pop_reached(self.core, out, 256)
        return list(out[:n])

    def telemetry_record(self) -> Telemetry:
        t = Telemetry()
        self.lib.fc_get_telemetry(self.core, C.byref(t))
        return t
