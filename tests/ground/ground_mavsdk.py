"""What the tests against the REAL MAVSDK share: a free port, bounded waits, MAVSDK as a ground
station (on a vehicle thread, or alone), the plugins of one vehicle, and a mission's progress."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from ground_vehicle_thread import VehicleThread
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission_raw import MissionRaw
from mavsdk.plugins.offboard import Offboard
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import Telemetry


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(pred: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.01)


def ground_station() -> Mavsdk:
    return Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))


def plugins(system: Any) -> dict[str, Any]:
    """The plugins the tests drive, by the names they use: tel, act, par, mission, offb."""
    return {
        "tel": Telemetry(system),
        "act": Action(system),
        "par": Param(system),
        "mission": MissionRaw(system),
        "offb": Offboard(system),
    }


@contextlib.contextmanager
def mavsdk_on_vehicle_thread(
    vehicle: Any, tick: Callable[[float], None]
) -> Iterator[tuple[Mavsdk, Any, VehicleThread]]:
    """(MAVSDK, its system, the vehicle thread): MAVSDK listening (``udpin://``) on a free
    port, the vehicle thread sending there (``udpout:``) with heartbeats at 5 Hz; MAVSDK is
    destroyed and the thread stopped at the end."""
    port = free_port()
    m = ground_station()
    vt = None
    try:
        m.add_any_connection(f"udpin://127.0.0.1:{port}")
        vt = VehicleThread([f"udpout:127.0.0.1:{port}"], vehicle, tick, heartbeat_hz=5.0)
        vt.start()
        system = m.first_autopilot(10.0)
        assert system is not None, "MAVSDK did not discover the vehicle within 10 s"
        yield m, system, vt
    finally:
        m.destroy()
        if vt is not None:
            vt.stop()


@contextlib.contextmanager
def mission_progress(
    mission: MissionRaw, total: int
) -> Iterator[tuple[threading.Event, list[tuple[int, int]]]]:
    """(done, progress) while subscribed to MAVSDK's mission progress: every (current, total)
    reported, and an event set when ``total`` of ``total`` items are done."""
    done = threading.Event()
    progress: list[tuple[int, int]] = []

    def on_progress(p, _ud):
        progress.append((p.current, p.total))
        if p.current == p.total == total:
            done.set()

    handle = mission.subscribe_mission_progress(on_progress)
    try:
        yield done, progress
    finally:
        mission.unsubscribe_mission_progress(handle)
