"""HIL link: transports, MAVLink 2 framing and signing, typed HIL records, lockstep and
real-time pacing, counters, serial budget. Imports neither the plant nor the controller.

The public API (architecture §4) is importable from here; the submodules load on first use,
so ``import hil_bridge.records`` stays cheap:

    from hil_bridge import open_transport, memory_pair, MavLink, SimulatorEnd, ControllerEnd
"""

import os as _os

# pymavlink's mavutil reads this at import time; MAVSDK and PX4 speak MAVLink 2.
_os.environ.setdefault("MAVLINK20", "1")

_EXPORTS = {
    "open_transport": "hil_bridge.transport",
    "parse_url": "hil_bridge.transport",
    "ACCEPTED_FORMS": "hil_bridge.transport",
    "TransportError": "hil_bridge.transport",
    "memory_pair": "hil_bridge.transport_memory",
    "pty_pair": "hil_bridge.transport_serial",
    "MavLink": "hil_bridge.link",
    "LinkCounters": "hil_bridge.counters",
    "LinkCountersSnapshot": "hil_bridge.counters",
    "SimulatorEnd": "hil_bridge.lockstep",
    "ControllerEnd": "hil_bridge.lockstep_controller",
    "LockstepTimeout": "hil_bridge.lockstep",
    "SigningConfig": "hil_bridge.signing",
    "load_key": "hil_bridge.signing",
    "RealtimePacer": "hil_bridge.realtime",
    "RealtimeSimulatorEnd": "hil_bridge.realtime",
    "check_serial_budget": "hil_bridge.budget",
    "SerialBudgetError": "hil_bridge.budget",
    "TlogWriter": "hil_bridge.tlog",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'hil_bridge' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
