"""A flight over the in-memory link in one thread (``run_memory``): the plant loop
(``plant.process.simulator_link.PlantLoop``) and a vehicle given as a Python callable,
through the very same MAVLink bytes as a networked run (strict lockstep).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from hil_bridge.link import MavLink
from hil_bridge.lockstep import LockstepTimeout
from hil_bridge.records import ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator
from plant.process.plant_run import PlantRunError, PlantRunResult
from plant.process.simulator_link import PlantLoop


def run_memory(
    setup: PlantSetup,
    answer: Callable[[SensorFrame, GroundTruthFrame | None, GpsFrame | None], ActuatorFrame],
    *,
    max_ticks: int | None = None,
    log_path: str | os.PathLike | None = None,
    tlog_path: str | os.PathLike | None = None,
    signing: Any = None,
) -> PlantRunResult:
    """Fly ``setup`` against ``answer`` over the in-memory link, in one thread, through the
    very same MAVLink bytes as a networked run (strict lockstep).

    answer(sensor, latest_truth, latest_gps) -> ActuatorFrame : the vehicle; called once per
        sensor frame, must answer that frame's ``t_us``.
    max_ticks : stop after this many ticks (needed when the setup has no duration).
    """
    from hil_bridge.lockstep_controller import ControllerEnd
    from hil_bridge.transport_memory import memory_pair

    if setup.duration_s is None and max_ticks is None:
        raise ValueError("run_memory: give the setup a duration_s or pass max_ticks")
    a, b = memory_pair("plant")
    plant_link = MavLink(a, 1, 200, signing=signing, tlog_path=tlog_path)
    vehicle_link = MavLink(b, 1, 1, signing=signing)
    ctl = ControllerEnd(vehicle_link, heartbeat=None)
    sim = Simulator(setup)
    loop = PlantLoop(sim, plant_link, log_path=log_path)
    try:
        while not loop.done and (max_ticks is None or loop.ticks < max_ticks):
            loop.send()
            sensor = ctl.poll(0.0)
            if sensor is None:
                raise PlantRunError(f"run_memory: the vehicle end got no sensor frame at tick "
                                    f"{loop.end.tick}")
            ctl.answer(answer(sensor, ctl.latest_truth, ctl.latest_gps))
            if not loop.receive(0.0):
                raise LockstepTimeout(
                    f"run_memory: no reply to tick {loop.end.tick} (time_usec {loop.end.t_us})",
                    tick=loop.end.tick, t_us=loop.end.t_us,
                    counters=plant_link.counters.snapshot(),
                )
        return replace(loop.result("duration" if loop.done else "ticks"),
                       vehicle_counters=vehicle_link.counters.snapshot())
    finally:
        loop.close_log()
        sim.close()
        plant_link.close()
        vehicle_link.close()
