"""Drive a vehicle through MAVSDK, as a ground-control script would: connect, set parameters,
upload the mission, arm, start it.

Every wait is bounded; every failure raises ``DriverError`` naming the step and MAVSDK's
result. The vehicle may be ours (``quadhil vehicle``) or any MAVLink autopilot.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from controller.law.events import MAV_FRAME_MISSION, MissionItemFields


def _route_mavsdk_log(path: str | os.PathLike):
    """MAVSDK's own log lines go to ``path`` instead of the console (the core logs from its
    threads; the file is written under a lock)."""
    from mavsdk.logging import log_subscribe

    log = open(path, "a", encoding="utf-8")  # noqa: SIM115 (closed by VehicleDriver.close)
    lock = threading.Lock()

    def handler(level: Any, message: str, file: str | None, line: int) -> bool:
        with lock:
            if not log.closed:
                log.write(f"{time.strftime('%H:%M:%S')} {level.name:<5} {message}\n")
                log.flush()
        return True  # handled: nothing on the console

    log_subscribe(handler)
    return log


def _name(result: Any) -> str:
    """A MAVSDK result by name (its enums are IntEnums: formatted, they print the number)."""
    return getattr(result, "name", None) or str(result)


_GONE_CHECK_S = 0.2  # how often the wait for a first HEARTBEAT asks whether the vehicle died


class DriverError(RuntimeError):
    """A step of driving the vehicle failed; the message names the step and the result."""


class VehicleDriver:
    """One MAVSDK connection to one vehicle.

    url : connection URL in pymavlink's or MAVSDK's spelling, ``udpin:127.0.0.1:14540`` or
        ``udpin://127.0.0.1:14540`` (``hil_bridge.transport.mavsdk_url``).
    gone : None, or ``f() -> reason | None``: while waiting for the vehicle's first
        HEARTBEAT, a reason (the vehicle's process exited ...) ends the wait at once.
    """

    def __init__(
        self,
        url: str,
        *,
        connect_timeout_s: float = 20.0,
        log_path: str | os.PathLike | None = None,
        gone: Callable[[], str | None] | None = None,
    ) -> None:
        from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk

        from hil_bridge.transport import mavsdk_url

        try:  # pymavlink's spelling (udpin:HOST:PORT) or MAVSDK's (udpin://HOST:PORT)
            url = mavsdk_url(url)
        except ValueError as exc:
            raise DriverError(f"vehicle URL: {exc}") from None
        self.url = url
        self._log = _route_mavsdk_log(log_path) if log_path is not None else None
        self._mavsdk = Mavsdk(
            Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        )
        self._closed = False
        try:
            result = self._mavsdk.add_any_connection(url)
            if result != ConnectionResult.SUCCESS:
                raise DriverError(f"MAVSDK: cannot open {url}: {_name(result)}")
            system = self._first_autopilot(url, connect_timeout_s, gone)
        except BaseException:
            self.close()
            raise
        from mavsdk.plugins.action import Action
        from mavsdk.plugins.mission_raw import MissionRaw
        from mavsdk.plugins.param import Param
        from mavsdk.plugins.telemetry import Telemetry

        self.system = system
        self.action = Action(system)
        self.mission = MissionRaw(system)
        self.param = Param(system)
        self.telemetry = Telemetry(system)

    def _first_autopilot(self, url: str, timeout_s: float, gone: Any) -> Any:
        """The vehicle, once its first HEARTBEAT comes; looking every ``_GONE_CHECK_S``
        whether ``gone()`` says it died (a process that exited never will)."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DriverError(f"MAVSDK: no vehicle heartbeat on {url} within {timeout_s:g} s")
            system = self._mavsdk.first_autopilot(min(left, _GONE_CHECK_S) if gone else left)
            if system is not None:
                return system
            why = gone() if gone is not None else None
            if why:
                raise DriverError(f"MAVSDK: no vehicle heartbeat on {url}: {why}")

    def set_params(self, values: Mapping[str, float], kinds: Mapping[str, str]) -> None:
        """Set each parameter and read it back; ``kinds`` maps name -> "int" | "float"."""
        from mavsdk.plugins.param import ParamError

        for name, value in values.items():
            try:
                if kinds[name] == "int":
                    self.param.set_param_int(name, int(value))
                    got = self.param.get_param_int(name)
                    ok = got == int(value)
                else:
                    self.param.set_param_float(name, float(value))
                    got = self.param.get_param_float(name)
                    ok = math.isclose(got, float(value), rel_tol=1e-6, abs_tol=1e-12)
            except ParamError as exc:
                raise DriverError(f"MAVSDK: setting parameter {name} = {value!r}: {exc}") from None
            if not ok:
                raise DriverError(f"MAVSDK: parameter {name} reads back {got!r}, set {value!r}")

    def upload_mission(self, items: Sequence[MissionItemFields]) -> None:
        from mavsdk.plugins.mission_raw import MissionItem, MissionRawError

        plan = [
            MissionItem(
                seq,
                MAV_FRAME_MISSION,
                it.command,
                1 if seq == 0 else 0,
                1,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                0,
            )
            for seq, it in enumerate(items)
        ]
        try:
            if plan:
                self.mission.upload_mission(plan)
            else:
                self.mission.clear_mission()
        except MissionRawError as exc:
            raise DriverError(f"MAVSDK: mission upload of {len(plan)} items: {exc}") from None

    def arm(self, timeout_s: float = 5.0) -> None:
        from mavsdk.plugins.action import ActionError

        try:
            self.action.arm()
        except ActionError as exc:
            raise DriverError(f"MAVSDK: arm: {exc}") from None
        self._wait(lambda: self.telemetry.armed(), timeout_s, "the armed state in telemetry")

    def start_mission(self) -> None:
        from mavsdk.plugins.mission_raw import MissionRawError

        try:
            self.mission.start_mission()
        except MissionRawError as exc:
            raise DriverError(f"MAVSDK: start mission: {exc}") from None

    def _wait(self, predicate: Any, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise DriverError(f"MAVSDK: timed out after {timeout_s:g} s waiting for {what}")
            time.sleep(0.02)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._mavsdk.destroy()
        if self._log is not None:
            from mavsdk.logging import log_unsubscribe

            log_unsubscribe()
            self._log.close()

    def __enter__(self) -> VehicleDriver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
