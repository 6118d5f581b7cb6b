"""Shared helpers of the bridge tests: sample records, peer processes that are always stopped."""

from __future__ import annotations

import contextlib
import json
import subprocess
import time

from hil_bridge.decode import FAST_DECODERS
from hil_bridge.peer import peer_process as _peer_process
from hil_bridge.records import ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from hil_bridge.wire import frame_msgid

CONTROLS = (0.25, 0.5, 0.75, 1.0) + (0.0,) * 12


def decode(frame: bytes):
    """The record of one HIL frame by the decoder the link's receive path uses
    (``decode.FAST_DECODERS``; ``decode.INVALID`` for a used NaN/inf value)."""
    return FAST_DECODERS[frame_msgid(frame)](frame)


def recv_until(link, n: int, timeout_s: float = 2.0) -> list:
    """At least ``n`` items from ``link`` (a ``MavLink``), or what came within ``timeout_s``."""
    out: list = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        out.extend(link.recv(0.05))
    return out


def sensor(t_us: int = 1000, **kw) -> SensorFrame:
    base = dict(
        t_us=t_us,
        accel_B_m_s2=(0.125, -0.25, -9.80665),
        gyro_B_rad_s=(0.001, -0.002, 0.003),
        mag_B_gauss=(0.21, 0.015, 0.43),
        abs_pressure_hPa=1013.25,
        diff_pressure_hPa=0.0,
        pressure_alt_m=12.5,
        temperature_degC=21.0,
        fields_updated=0x1FFF,
        sensor_id=0,
    )
    base.update(kw)
    return SensorFrame(**base)


def actuator(t_us: int = 1000, **kw) -> ActuatorFrame:
    base = dict(t_us=t_us, controls=CONTROLS, mode=129, flags=1)
    base.update(kw)
    return ActuatorFrame(**base)


def gps(t_us: int = 1000, **kw) -> GpsFrame:
    base = dict(
        t_us=t_us, lat_deg=47.3977419, lon_deg=8.5455938, alt_m=488.123,
        vel_N_m_s=(1.23, -0.45, 0.06), ground_speed_m_s=1.31, cog_deg=339.9,
        eph_m=0.3, epv_m=0.4, fix_type=3, satellites_visible=12, gps_id=0, yaw_deg=None,
    )  # fmt: skip
    base.update(kw)
    return GpsFrame(**base)


def truth(t_us: int = 1000, **kw) -> GroundTruthFrame:
    base = dict(
        t_us=t_us, q_NB=(0.9961947, 0.0871557, 0.0, 0.0), omega_B_rad_s=(0.1, -0.2, 0.3),
        lat_deg=47.3977419, lon_deg=8.5455938, alt_m=489.5, vel_N_m_s=(0.5, -0.25, -0.1),
        accel_B_m_s2=(0.2, -0.1, -9.7), ind_airspeed_m_s=0.0, true_airspeed_m_s=0.0,
    )  # fmt: skip
    base.update(kw)
    return GroundTruthFrame(**base)


def peer_process(*args: str) -> contextlib.AbstractContextManager[subprocess.Popen]:
    """``python -m hil_bridge.peer ARGS`` with stdout piped; always terminated then killed."""
    return _peer_process(*args, capture=True)


def peer_report(proc: subprocess.Popen, timeout_s: float = 30.0) -> dict:
    """Wait for a peer to exit and return its JSON report (stderr shown on failure)."""
    out, err = proc.communicate(timeout=timeout_s)
    assert proc.returncode == 0, f"peer exited {proc.returncode}: {err}"
    return json.loads(out.strip().splitlines()[-1])
