"""Speed figures of the ground link (``run(quick) -> dict[str, float]``, for ``quadhil bench``).

* ``controller_ground_link_idle_us``: one ``service()`` call with nothing pending and
  nothing due, the cost paid on almost every iteration of the 1 kHz loop;
* ``controller_ground_link_mean_us``: mean cost per call over simulated seconds of the
  default streams at 1 kHz on two links (ATTITUDE, ATTITUDE_QUATERNION, ATTITUDE_TARGET,
  HIGHRES_IMU at 50 Hz, estimates at 10 Hz, ...), nobody listening;
* ``controller_ground_link_p99_us``: the 99th percentile of the per-call cost in that run
  (the calls that send: streams are staggered, so a call sends a frame or two per link).

The flight core is a static stand-in (a fixed telemetry snapshot), so the figures are the
ground link's own cost, not the controller's.
"""

from __future__ import annotations

import socket
import time

from controller.core.vehicle_api import MODE_STABILIZED, CommandResult, VehicleTelemetry
from controller.law.param_table import ParamSpec, ParamTable
from controller.vehicle.ground_link import GroundLink

_OK = CommandResult(True)


class _StaticVehicle:
    """VehicleControl returning one fixed snapshot (sensor data present, disarmed)."""

    def __init__(self) -> None:
        self.params = ParamTable([ParamSpec("BENCH_K", 1.0, 0.0, 2.0, "1", "bench gain")])
        self._tel = VehicleTelemetry(
            t_us=1_000_000, armed=False, mode=MODE_STABILIZED, hil_connected=True,
            q_NB=(0.99, 0.1, 0.05, 0.02), omega_B_rad_s=(0.01, -0.02, 0.0),
            q_NB_cmd=(1.0, 0.0, 0.0, 0.0), omega_B_cmd_rad_s=(0.0, 0.0, 0.0), thrust_cmd=0.5,
            accel_B_m_s2=(0.0, 0.0, -9.81), gyro_B_rad_s=(0.01, -0.02, 0.0),
            mag_B_gauss=(0.21, 0.0, 0.43), abs_pressure_hPa=1013.0, temperature_degC=15.0,
            pressure_alt_m=0.0, height_m=1.5, vz_up_m_s=0.0, adaptive=True,
            theta_hat=(0.1, 0.2, 0.3), lambda_hat=(1.0, 1.0, 1.0), tau_d_hat=(0.0, 0.0, 0.0),
            landed=False, mission_current=0, mission_count=0,
        )

    def telemetry(self) -> VehicleTelemetry:
        return self._tel

    def arm(self): return _OK
    def disarm(self): return _OK
    def set_adaptation(self, enabled): return _OK
    def set_mode(self, mode): return _OK
    def set_offboard_setpoint(self, setpoint): return None
    def load_mission(self, events): return _OK
    def clear_mission(self): return _OK
    def set_mission_current(self, seq): return _OK
    def pop_reached(self): return []
    def params_changed(self): return None


def _sink() -> socket.socket:
    """A bound UDP socket that receives (and drops) what the ground link sends."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s


def run(quick: bool = False) -> dict[str, float]:
    sinks = [_sink(), _sink()]
    gl = GroundLink([f"udpout:127.0.0.1:{s.getsockname()[1]}" for s in sinks], _StaticVehicle())
    try:
        # streaming: 1 kHz calls over simulated seconds
        n_calls = 2_000 if quick else 10_000
        costs = []
        clock = time.perf_counter
        t0 = clock()
        for k in range(n_calls):
            c0 = clock()
            gl.service(100.0 + k * 1e-3)
            costs.append(clock() - c0)
        mean_us = (clock() - t0) / n_calls * 1e6
        costs.sort()
        p99_us = costs[int(0.99 * n_calls)] * 1e6
        # idle: nothing pending, nothing due (less than a millisecond after the last call)
        n_idle = 20_000 if quick else 200_000
        t = 100.0 + (n_calls - 1) * 1e-3 + 1e-5
        t0 = clock()
        for _ in range(n_idle):
            gl.service(t)
        idle_us = (clock() - t0) / n_idle * 1e6
        for s in sinks:  # drain so the kernel buffers do not fill across repetitions
            s.setblocking(False)
            try:
                while s.recv(65535):
                    pass
            except BlockingIOError:
                pass
    finally:
        gl.close()
        for s in sinks:
            s.close()
    return {
        "controller_ground_link_idle_us": idle_us,
        "controller_ground_link_mean_us": mean_us,
        "controller_ground_link_p99_us": p99_us,
    }


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key:<36} {value:10.2f}")
