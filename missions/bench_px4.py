"""PX4 lockstep speed on our plant (``quadhil bench`` part ``px4``, when ``PX4_SITL_BUILD``
names a build; otherwise the part reports nothing and says why).

* ``px4_hover_rtf``: × real time of the plant and the real PX4 in lockstep at 250 Hz over
  TCP during a hover (``missions.px4_check.fly_check``: boot, take-off to 2.5 m, hover,
  land); ``px4_flight_rtf`` over the whole flight (boot, take-off, landing included);
  ``px4_tick_us`` wall µs per tick in the hover.
* reference, measured in the same run: ``plant_250hz_tick_us``, the plant alone simulating
  the same vehicle in hover at 250 Hz (4 physics steps a tick, its frames built), no link;
  ``px4_tick_ratio`` is ``px4_tick_us`` over it (what PX4, the TCP round trip and the plant
  loop add).
"""

from __future__ import annotations

import sys
import tempfile
import time


def _plant_tick_us(ticks: int) -> float:
    from hil_bridge.records import ActuatorFrame
    from missions.px4_flight import px4_setup
    from plant.physics.simulator import Simulator

    setup = px4_setup(seed=0, start="hover", start_height_m=2.5)
    u = setup.vehicle.hover_command()
    sim = Simulator(setup)
    act = ActuatorFrame(0, (u, u, u, u) + (0.0,) * 12, 128, 0)  # armed, at trim
    try:
        t0 = time.perf_counter()
        for _ in range(ticks):
            sim.frames()
            sim.advance(act)
        return (time.perf_counter() - t0) / ticks * 1e6
    finally:
        sim.close()


def run(quick: bool = False) -> dict[str, float]:
    from missions.px4_check import fly_check
    from missions.px4_sitl import ENV_BUILD, px4_skip_reason

    reason = px4_skip_reason()
    if reason is not None:
        print(f"bench: px4: skipped: {reason}", file=sys.stderr)
        return {}
    import os

    hover_s = 4.0 if quick else 15.0
    with tempfile.TemporaryDirectory(prefix="quadhil-bench-px4-") as tmp:
        rep = fly_check(os.environ[ENV_BUILD], tmp, seed=0, hover_s=hover_s)
    plant_us = _plant_tick_us(1000 if quick else 5000)
    tick_us = 4000.0 / rep["hover_real_time_factor"]
    return {
        "px4_hover_rtf": rep["hover_real_time_factor"],
        "px4_flight_rtf": rep["real_time_factor"],
        "px4_tick_us": tick_us,
        "plant_250hz_tick_us": plant_us,
        "px4_tick_ratio": tick_us / plant_us,
    }
