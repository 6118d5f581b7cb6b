"""INFO STATUSTEXT on the vehicle's state changes, phrased as PX4's commander phrases its own.

PX4 says "Armed by external command" / "Disarmed by external command" when a ground station
armed or disarmed it; other causes are named ("Disarmed by link loss" ...: here the vehicle
process states HIL link losses itself, ``controller.vehicle.process``). PX4 sends no text for a mode
change (QGroundControl speaks the HEARTBEAT's mode); this vehicle says "Flight mode: NAME"
with PX4's name, so a console-only ground station (MAVProxy) shows it too. The adaptation
switch (the paper's MRAC on/off, by command or mission item) is announced as well. Payload
events are the plant's: the vehicle does not see them (only their effect, through the MRAC).
"""

from __future__ import annotations

from controller.core.vehicle_api import VehicleTelemetry


class StateAnnouncer:
    """Texts for the changes between successive snapshots (armed, mode, adaptation).

    ``by_command()`` marks the next change as a ground station's ("by external command").
    """

    def __init__(self) -> None:
        self._last: tuple[bool, int, bool] | None = None
        self._by_command = False

    def by_command(self) -> None:
        self._by_command = True

    def changes(self, tel: VehicleTelemetry) -> list[str]:
        state = (tel.armed, tel.mode.custom_mode, tel.adaptive)
        last, self._last = self._last, state
        by_command, self._by_command = self._by_command, False
        if last is None or last == state:
            return []
        cause = " by external command" if by_command else ""
        out = []
        if tel.armed != last[0]:
            out.append(("Armed" if tel.armed else "Disarmed") + cause)
        if state[1] != last[1]:
            out.append(f"Flight mode: {tel.mode}")
        if tel.adaptive != last[2]:
            out.append(f"Adaptation {'on' if tel.adaptive else 'off'} (MRAC)")
        return out
