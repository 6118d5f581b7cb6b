"""The plant loop over the bridge's transports, in process: the in-memory run (bit-identical
logs), UDP and serial (pseudo-terminal) servers, SET_MESSAGE_INTERVAL, real-time pacing and
link loss."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from hil_bridge.link import MavLink
from hil_bridge.lockstep_controller import ControllerEnd
from hil_bridge.records import ActuatorFrame
from hil_bridge.transport import open_transport
from hil_bridge.transport_memory import memory_pair
from hil_bridge.transport_serial import pty_pair
from plant.model.events import AttachPayload, Disturbance
from plant.model.params import VehicleParams, geometry_profile
from plant.model.setup import PlantSetup
from plant.physics.plant_log import PLANT_LOG_COLUMNS
from plant.physics.simulator import Simulator
from plant.process.memory_flight import run_memory
from plant.process.simulator_link import PlantLoop

V = VehicleParams()
U_H = V.hover_command()
_M = np.array(geometry_profile("paper", V.rotor_offset_m).allocation_matrix(
    V.moment_coefficient_m))
_M_INV = np.linalg.inv(_M)


def damper(sensor, truth, gps) -> ActuatorFrame:
    """A rate damper on the noisy gyro (so sensor noise reaches the physics): τ = −K ω."""
    w = np.array(sensor.gyro_B_rad_s)
    tau = -0.02 * w
    f = _M_INV @ np.array([*tau, V.mass_kg * V.gravity_m_s2])
    omega = np.sqrt(np.clip(f, 0.0, None) / V.thrust_coefficient_N_s2_rad2)
    u = tuple(float(x) for x in np.clip(V.command_for_speed(omega), 0.0, 1.0))
    return ActuatorFrame(sensor.t_us, (*u, *(0.0,) * 12), 129, 1)


def _flight(seed: int) -> PlantSetup:
    return PlantSetup(seed=seed, duration_s=1.2, events=(
        AttachPayload(400_000, 0.08, (0.1237, 0.1237, 0.0)),
        Disturbance(800_000, (0.0, 0.0, 0.01), 100_000),
    ))


def test_same_mission_and_seed_give_bit_identical_logs(tmp_path):
    # GIVEN one setup and seed flown closed loop (noisy gyro feedback) over the in-memory
    # MAVLink WHEN flown twice THEN the two plant.csv files are identical byte for byte, and
    # a third run with another seed differs
    logs = []
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        path = tmp_path / f"{name}.csv"
        result = run_memory(_flight(seed), damper, log_path=path)
        assert result.ended == "duration" and result.ticks == 1200
        logs.append(path.read_bytes())
    assert logs[0] == logs[1]
    assert logs[0] != logs[2]
    header = logs[0].split(b"\n", 1)[0].decode()
    assert header == ",".join(PLANT_LOG_COLUMNS)


def test_in_memory_run_flies_the_same_as_the_bare_simulator(tmp_path):
    # GIVEN the same setup WHEN flown through MAVLink bytes (run_memory) and by calling the
    # Simulator directly with the decoded frames THEN the truth rows agree to float32 (the
    # wire carries float32 sensors and commands)
    path = tmp_path / "p.csv"
    run_memory(_flight(1), damper, log_path=path, max_ticks=300)
    wire = np.loadtxt(path, delimiter=",", skiprows=1)
    with Simulator(_flight(1)) as sim:
        rows = []
        for _ in range(300):
            sensor = sim.frames()[0]
            f32 = sensor._replace(gyro_B_rad_s=tuple(np.float32(sensor.gyro_B_rad_s).tolist()))
            act = damper(f32, None, None)
            act = act._replace(controls=tuple(np.float32(act.controls).tolist()))
            sim.advance(act)
            rows.append(sim.truth_row())
    assert np.allclose(wire, np.array(rows, dtype=float), rtol=1e-9, atol=1e-9)


def test_set_message_interval_changes_the_truth_rate_and_is_acked():
    # GIVEN an in-memory flight WHEN the vehicle asks HIL_STATE_QUATERNION every 20 000 µs
    # THEN the plant acknowledges (MAV_RESULT_ACCEPTED) and sends it at 50 Hz from then on
    from pymavlink.dialects.v20 import common as mavlink

    a, b = memory_pair()
    plant_link, vehicle_link = MavLink(a, 1, 200), MavLink(b, 1, 1)
    ctl = ControllerEnd(vehicle_link, heartbeat=None)
    with Simulator(PlantSetup()) as sim:
        loop = PlantLoop(sim, plant_link)
        vehicle_link.send(mavlink.MAVLink_command_long_message(
            1, 200, 511, 0, 115, 20_000, 0, 0, 0, 0, 0))
        truths = 0
        for _ in range(1000):
            loop.send()
            s = ctl.poll(0.0)
            truths += ctl.latest_truth is not None and ctl.latest_truth.t_us == s.t_us
            ctl.answer(ActuatorFrame(s.t_us, (U_H,) * 4 + (0.0,) * 12, 129, 1))
            assert loop.receive(0.0)
    acks = [m for m in ctl.other_messages if m.get_type() == "COMMAND_ACK"]
    assert [(m.command, m.result) for m in acks] == [(511, mavlink.MAV_RESULT_ACCEPTED)]
    assert truths in (50, 51)
    assert loop.message_intervals == {115: 20_000}


def _serve_in_thread(loop: PlantLoop) -> tuple[threading.Thread, dict]:
    out: dict = {}

    def run():
        try:
            out["result"] = loop.run()
        except BaseException as exc:  # reported by the test
            out["error"] = exc

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return th, out


def _answer(ctl: ControllerEnd, n: int, timeout_s: float = 5.0) -> list[int]:
    times = []
    deadline = time.monotonic() + timeout_s
    while len(times) < n and time.monotonic() < deadline:
        s = ctl.poll(0.05)
        if s is not None:
            times.append(s.t_us)
            ctl.answer(ActuatorFrame(s.t_us, (U_H,) * 4 + (0.0,) * 12, 129, 1))
    return times


def test_udp_server_flies_a_lockstep_mission():
    # GIVEN the plant serving udpin on an ephemeral port WHEN a vehicle (udpout) answers
    # every frame THEN 300 ticks of mission fly and the run ends by duration
    server = open_transport("udpin:127.0.0.1:0")
    port = server.local_address[1]
    plant_link = MavLink(server, 1, 200)
    vehicle_link = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    ctl = ControllerEnd(vehicle_link)  # sends HEARTBEATs until sensor data flows
    sim = Simulator(PlantSetup(duration_s=0.3))
    loop = PlantLoop(sim, plant_link, boot_timeout_s=10.0)
    th, out = _serve_in_thread(loop)
    try:
        times = _answer(ctl, 300)
        th.join(10.0)
    finally:
        vehicle_link.close()
        th.join(10.0)
        sim.close()
        plant_link.close()
    assert "error" not in out, out.get("error")
    assert out["result"].ended == "duration" and out["result"].ticks == 300
    assert times == [1000 * (k + 1) for k in range(300)]


@pytest.mark.parametrize("policy", ["strict", "px4"])
def test_tcp_peer_that_leaves_mid_flight_ends_the_run_at_once(policy):
    # GIVEN the plant serving tcpin with a 10 s reply timeout WHEN the vehicle answers 200
    # ticks of a 5 s mission and then closes its connection THEN the run stops with
    # PlantRunError naming the peer's departure (not a reply timeout), well before 10 s
    from plant.process.plant_run import PlantRunError

    server = open_transport("tcpin:127.0.0.1:0")
    port = server.local_address[1]
    plant_link = MavLink(server, 1, 200)
    vehicle_link = MavLink(open_transport(f"tcp:127.0.0.1:{port}"), 1, 1)
    ctl = ControllerEnd(vehicle_link)
    sim = Simulator(PlantSetup(duration_s=5.0))
    loop = PlantLoop(sim, plant_link, policy=policy, reply_timeout_s=10.0, boot_timeout_s=10.0)
    th, out = _serve_in_thread(loop)
    try:
        assert len(_answer(ctl, 200)) == 200
        vehicle_link.close()
        left = time.monotonic()
        th.join(15.0)
        took_s = time.monotonic() - left
    finally:
        vehicle_link.close()
        th.join(15.0)
        sim.close()
        plant_link.close()
    assert isinstance(out.get("error"), PlantRunError), out
    assert "the HIL peer left" in str(out["error"])
    assert took_s < 3.0
    # AND it names the real last tick: the 200 answered (px4: and the one held), the sensor
    # time of the tick left unanswered (it said "tick -1 (time_usec None)" once)
    snap = plant_link.counters.snapshot()
    n = snap.replies + snap.missing_replies
    assert snap.replies == 200 and n == {"strict": 200, "px4": 201}[policy]
    assert f"after tick {n} (sim t {(n + 1) / 1000:.3f} s, time_usec {(n + 1) * 1000})" in str(
        out["error"])


def test_a_new_udp_peer_taking_over_a_lockstep_flight_ends_it_with_a_clear_error():
    # GIVEN a lockstep flight over UDP (peer timeout 0.2 s, reply timeout 10 s) whose
    # vehicle answers 100 ticks and falls silent
    from plant.process.plant_run import PlantRunError

    server = open_transport("udpin:127.0.0.1:0", peer_timeout_s=0.2)
    port = server.local_address[1]
    plant_link = MavLink(server, 1, 200)
    first = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    second = MavLink(open_transport(f"udpout:127.0.0.1:{port}"), 1, 1)
    sim = Simulator(PlantSetup(duration_s=5.0))
    loop = PlantLoop(sim, plant_link, reply_timeout_s=10.0, boot_timeout_s=10.0)
    th, out = _serve_in_thread(loop)
    try:
        assert len(_answer(ControllerEnd(first), 100)) == 100
        first.close()
        # WHEN another vehicle (a restarted one) speaks after the silence and answers
        time.sleep(0.3)
        _answer(ControllerEnd(second), 1, timeout_s=5.0)
        th.join(10.0)
    finally:
        first.close()
        second.close()
        th.join(10.0)
        sim.close()
        plant_link.close()
    # THEN the flight ends (it cannot go on with a vehicle that did not fly it), naming
    # the takeover and the last tick flown; the new peer was taken once, from silence
    error = out.get("error")
    assert isinstance(error, PlantRunError), out
    assert "a new HIL peer" in str(error) and "took over after tick 100" in str(error)
    assert "cannot go on with another vehicle" in str(error)
    snap = plant_link.counters.snapshot()
    assert (snap.peer_connects, snap.peer_losses) == (2, 1)


def test_serial_device_flies_a_lockstep_mission():
    # GIVEN the plant opening a serial device (the slave of a pseudo-terminal) WHEN the
    # vehicle on the other end answers every frame THEN the mission flies to its end
    master = pty_pair()
    vehicle_link = MavLink(master, 1, 1)
    plant_link = MavLink(open_transport(f"{master.slave_path},921600"), 1, 200)
    ctl = ControllerEnd(vehicle_link, heartbeat=None)
    sim = Simulator(PlantSetup(duration_s=0.2, rate_hz=250))
    loop = PlantLoop(sim, plant_link, boot_timeout_s=10.0)
    th, out = _serve_in_thread(loop)
    try:
        times = _answer(ctl, 50)
        th.join(10.0)
    finally:
        th.join(10.0)
        sim.close()
        plant_link.close()
        vehicle_link.close()
    assert "error" not in out, out.get("error")
    assert out["result"].ended == "duration"
    assert times == [4000 * (k + 1) for k in range(50)]


def test_real_time_mode_paces_on_the_wall_clock_and_stops_rotors_on_link_loss(tmp_path):
    # GIVEN real-time mode at 250 Hz for 1 s with a 0.2 s link-loss limit WHEN the vehicle
    # answers for about 0.3 s and then falls silent THEN the run takes about 1 s of wall
    # time, the link loss is counted once and from then on the logged command is zero
    a, b = memory_pair()
    plant_link, vehicle_link = MavLink(a, 1, 200), MavLink(b, 1, 1)
    ctl = ControllerEnd(vehicle_link, heartbeat=None)
    sim = Simulator(PlantSetup(duration_s=1.0, rate_hz=250))
    log = tmp_path / "rt.csv"
    loop = PlantLoop(sim, plant_link, mode="realtime", link_loss_s=0.2, log_path=log)
    t0 = time.monotonic()
    th, out = _serve_in_thread(loop)
    try:
        _answer(ctl, 75)  # 0.3 s at 250 Hz
        th.join(10.0)
    finally:
        th.join(10.0)
        sim.close()
        plant_link.close()
        vehicle_link.close()
    wall = time.monotonic() - t0
    assert "error" not in out, out.get("error")
    result = out["result"]
    assert result.ended == "duration" and result.link_losses == 1
    assert 0.9 < wall < 2.0
    rows = np.loadtxt(log, delimiter=",", skiprows=1)
    u1 = rows[:, PLANT_LOG_COLUMNS.index("u1")]
    assert u1[10] == pytest.approx(U_H, rel=1e-6)
    assert np.all(u1[-50:] == 0.0)  # the last 0.2 s: link lost, rotors stopped
    assert result.counters.missing_replies > 100


def test_tlog_records_every_frame_and_signing_passes_through(tmp_path):
    # GIVEN an in-memory flight with a signing key on both ends and a tlog WHEN flown for
    # 100 ticks THEN pymavlink reads the tlog back: 100 signed HIL_SENSOR frames with
    # increasing time_usec and 100 HIL_ACTUATOR_CONTROLS
    from pymavlink import mavutil

    key = "ab" * 32
    tlog = tmp_path / "flight.tlog"
    result = run_memory(PlantSetup(), damper, max_ticks=100, tlog_path=tlog, signing=key)
    assert result.ticks == 100
    assert result.counters.signature_rejects == 0
    log = mavutil.mavlink_connection(str(tlog))
    sensors, actuators, signed = [], 0, 0
    while (m := log.recv_match()) is not None:
        if m.get_type() == "HIL_SENSOR":
            sensors.append(m.time_usec)
            signed += m.get_msgbuf()[2] & 1  # incompat_flags: MAVLINK_IFLAG_SIGNED
        elif m.get_type() == "HIL_ACTUATOR_CONTROLS":
            actuators += 1
    log.close()
    assert sensors == [1000 * (k + 1) for k in range(100)]
    assert signed == 100 and actuators == 100


def test_the_vehicles_start_is_its_first_armed_answer_applied_or_not():
    # GIVEN the first armed reply applied and earlier ones that were not (real time)
    from plant.process.simulator_link import _first_armed

    # THEN the earliest is the tick the vehicle armed on; none at all is None
    assert _first_armed(2000, 1500, None) == 1500
    assert _first_armed(1000, None, 1500) == 1000
    assert _first_armed(2000, None, None) == 2000
    assert _first_armed(None, None, 1500) == 1500
    assert _first_armed(None, None, None) is None
