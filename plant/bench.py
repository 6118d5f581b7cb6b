"""Plant speed figures for ``quadhil bench`` (``run(quick) -> dict[str, float]``).

A hovering flight (the paper's vehicle, default sensors, commands varying every tick so the
rotor lag and the gyroscopic correction do real work) is timed tick by tick:

* ``plant_tick_us`` (median), ``plant_tick_p90_us``, ``plant_tick_p99_us``: one 1 kHz tick,
  ``Simulator.advance`` (events, rotors, the physics step with its wrench and state read,
  the specific force, IMU, and mag/baro/GPS/truth when due) plus ``frames()``.
* ``plant_tick_encoded_us`` (median), ``plant_tick_encoded_p90_us``: the same tick plus the
  MAVLink 2 encoding of its outgoing frames (``hil_bridge.codec.Encoder``).
* ``plant_tick_250hz_us``: one 250 Hz tick (four 1 kHz physics sub-steps), the PX4 setting.
* References measured in the same run: ``pybullet_step_us`` (bare ``stepSimulation`` of one
  body) and ``pybullet_state_us`` (``getBasePositionAndOrientation`` + ``getBaseVelocity``).
* ``plant_payload_event_us``: attaching a payload (rebuilding the base), once per event.
"""

from __future__ import annotations

import math
import statistics
import time

import pybullet as pb

from hil_bridge.codec import Encoder
from hil_bridge.records import ActuatorFrame
from plant.model.events import AttachPayload
from plant.model.frames import enu_from_ned
from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator


def _commands(sim: Simulator, ticks: int) -> list[ActuatorFrame]:
    u_h = sim.setup.vehicle.hover_command()
    out = []
    for k in range(ticks):
        u = tuple(u_h + 0.002 * math.sin(0.01 * k + i) for i in range(4))
        out.append(ActuatorFrame(0, (*u, *(0.0,) * 12), 129, 1))
    return out


def _time_ticks(setup: PlantSetup, ticks: int, encode: bool) -> list[float]:
    per_tick = []
    with Simulator(setup) as sim:
        cmds = _commands(sim, ticks)
        enc = Encoder(1, 200)
        frames = sim.frames
        advance = sim.advance
        clock = time.perf_counter_ns
        for k in range(ticks):
            act = cmds[k]._replace(t_us=sim.t_us)
            t0 = clock()
            advance(act)
            sensor, gps, truth = frames()
            if encode:
                enc.sensor(sensor)
                if gps is not None:
                    enc.gps(gps)
                if truth is not None:
                    enc.truth(truth)
            per_tick.append((clock() - t0) / 1000.0)
    return per_tick


def _pct(values: list[float], p: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(p / 100.0 * len(s)))]


def _pybullet_reference(n: int) -> tuple[float, float]:
    c = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(*enu_from_ned((0.0, 0.0, 9.81)), physicsClientId=c)
        pb.setTimeStep(1e-3, physicsClientId=c)
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(0.15, 0.15, 0.04),
                                      physicsClientId=c)
        body = pb.createMultiBody(0.8, col, basePosition=(0, 0, 10), physicsClientId=c)
        t0 = time.perf_counter()
        for _ in range(n):
            pb.stepSimulation(physicsClientId=c)
        step = (time.perf_counter() - t0) / n * 1e6
        t0 = time.perf_counter()
        for _ in range(n):
            pb.getBasePositionAndOrientation(body, physicsClientId=c)
            pb.getBaseVelocity(body, physicsClientId=c)
        state = (time.perf_counter() - t0) / n * 1e6
    finally:
        pb.disconnect(physicsClientId=c)
    return step, state


def _payload_event_us(repeats: int) -> float:
    times = []
    for _ in range(repeats):
        setup = PlantSetup(events=(AttachPayload(0, 0.08, (0.1237, 0.1237, 0.0)),))
        with Simulator(setup) as sim:
            u = sim.setup.vehicle.hover_command()
            act = ActuatorFrame(sim.t_us, (u,) * 4 + (0.0,) * 12, 129, 1)
            t0 = time.perf_counter_ns()
            sim.advance(act)  # the event tick: rebuild + one physics tick
            times.append((time.perf_counter_ns() - t0) / 1000.0)
    return statistics.median(times)


def run(quick: bool = False) -> dict[str, float]:
    ticks = 3000 if quick else 30000
    plain = _time_ticks(PlantSetup(seed=1), ticks, encode=False)
    encoded = _time_ticks(PlantSetup(seed=1), ticks, encode=True)
    pxr = _time_ticks(PlantSetup(seed=1, rate_hz=250), ticks // 4, encode=False)
    step_us, state_us = _pybullet_reference(ticks)
    return {
        "plant_tick_us": statistics.median(plain),
        "plant_tick_p90_us": _pct(plain, 90),
        "plant_tick_p99_us": _pct(plain, 99),
        "plant_tick_encoded_us": statistics.median(encoded),
        "plant_tick_encoded_p90_us": _pct(encoded, 90),
        "plant_tick_250hz_us": statistics.median(pxr),
        "plant_payload_event_us": _payload_event_us(5 if quick else 20),
        "pybullet_step_us": step_us,
        "pybullet_state_us": state_us,
    }


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key:<28} {value:10.2f}")
