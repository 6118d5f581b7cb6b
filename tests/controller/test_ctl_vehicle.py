"""The vehicle process (``quadhil vehicle``) on real links: TCP, UDP, a serial pty.

The test plays the plant (the server of the HIL link, PX4 convention) with the PyBullet
``Simulator`` behind a strict-lockstep ``SimulatorEnd``, and starts the vehicle as a separate
process on an ephemeral port. Every process is stopped in a ``finally``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from hil_bridge import MavLink, SimulatorEnd, open_transport
from hil_bridge.records import MODE_FLAG_SAFETY_ARMED
from hil_bridge.transport_serial import pty_pair
from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator

ROOT = Path(__file__).resolve().parents[2]


@contextmanager
def vehicle_process(*args: str):
    """``quadhil vehicle ARGS`` as a child process; stderr is returned by ``proc.stderr``."""
    env = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1")
    if "--api" not in args:
        args = (*args, "--api", "none")  # no ground link to the user's PX4 ports from tests
    proc = subprocess.Popen([sys.executable, "-m", "missions", "vehicle", *args], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


def _fly_lockstep(sim: Simulator, end: SimulatorEnd, ticks: int) -> list:
    """Boot (strict: tick 0 re-sent until answered), then ``ticks`` lockstep ticks."""
    def frames(_k):
        s, gps, truth = sim.frames()
        return s, tuple(x for x in (gps, truth) if x is not None)

    replies = [end.boot(frames, timeout_s=20.0)]
    sim.advance(replies[0])
    for _ in range(ticks - 1):
        sensor, extras = frames(0)
        end.send_tick(sensor, extras)
        r = end.wait_reply()
        replies.append(r)
        sim.advance(r)
    return replies


def _finish(proc, timeout_s: float = 10.0) -> str:
    proc.terminate()
    _, err = proc.communicate(timeout=timeout_s)
    return err


def test_tcp_vehicle_answers_every_sensor_frame_and_holds_hover(tmp_path):
    # GIVEN the plant listening on TCP (ephemeral port) and the vehicle started with --arm
    server = open_transport("tcpin:127.0.0.1:0")
    port = server.local_address[1]
    link = MavLink(server, system_id=1, component_id=200)
    end = SimulatorEnd(link, policy="strict", reply_timeout_s=5.0)
    log = tmp_path / "vehicle.csv"
    try:
        with vehicle_process("--hil", f"tcp:127.0.0.1:{port}", "--arm", "--log", str(log)) \
                as proc, Simulator(PlantSetup(seed=4)) as sim:
            # WHEN 800 ticks are flown in strict lockstep
            replies = _fly_lockstep(sim, end, 800)
            h = -sim.state.p_N_m[2]
            err = _finish(proc)
    finally:
        link.close()
    # THEN each tick got exactly one answer for its time, armed, and the vehicle hovers
    c = link.counters.snapshot()
    assert len(replies) == 800 and c.replies == 800 and c.duplicate_replies == 0
    assert all(r.mode & MODE_FLAG_SAFETY_ARMED for r in replies)
    assert abs(h - 1.5) < 0.25
    assert proc.returncode == 0, err
    assert "sensor data flowing" in err
    rows = log.read_text().splitlines()
    assert len(rows) == 801 and rows[0].startswith("t_us,")


def test_udp_vehicle_says_hello_until_data_flows_and_disarms_when_it_stops(tmp_path):
    # GIVEN the plant serving UDP, the vehicle (udpout, armed) started before any data
    import threading

    server = open_transport("udpin:127.0.0.1:0")
    port = server.local_address[1]
    link = MavLink(server, system_id=1, component_id=200)
    end = SimulatorEnd(link, policy="strict", reply_timeout_s=5.0)
    lines: list[str] = []
    try:
        with vehicle_process("--hil", f"udpout:127.0.0.1:{port}", "--arm",
                             "--link-timeout-s", "0.5") as proc, \
                Simulator(PlantSetup(seed=4)) as sim:
            reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
            reader.start()
            # WHEN nothing is sent THEN HEARTBEATs arrive, about every 0.5 s (never faster:
            # however slowly this host starts the process, the interval has a floor)
            beats: list[float] = []
            deadline = time.monotonic() + 60.0
            while len(beats) < 2 and time.monotonic() < deadline:
                beats += [time.monotonic() for m in link.recv(0.05)
                          if getattr(m, "get_type", lambda: "")() == "HEARTBEAT"]
            # WHEN then flown for 200 ticks and the stream stops
            replies = _fly_lockstep(sim, end, 200)
            deadline = time.monotonic() + 30.0
            while not any("HIL link lost" in line for line in lines):
                assert time.monotonic() < deadline and proc.poll() is None, "".join(lines)
                time.sleep(0.05)
            proc.terminate()
            proc.wait(10)
            reader.join(10)
    finally:
        link.close()
    assert len(beats) == 2 and beats[1] - beats[0] > 0.4
    assert len(replies) == 200 and all(r.armed for r in replies)
    # THEN the vehicle disarms and says so
    err = "".join(lines)
    assert "HIL link lost" in err and "disarmed" in err


def test_the_vehicle_summary_reports_its_ticks_counters_and_own_peak_memory(tmp_path):
    # GIVEN the vehicle over UDP with a tick log and --summary-json
    server = open_transport("udpin:127.0.0.1:0")
    link = MavLink(server, system_id=1, component_id=200)
    end = SimulatorEnd(link, policy="strict", reply_timeout_s=5.0)
    summary = tmp_path / "vehicle_summary.json"
    try:
        with vehicle_process("--hil", f"udpout:127.0.0.1:{server.local_address[1]}", "--arm",
                             "--log", str(tmp_path / "vehicle.csv"),
                             "--summary-json", str(summary)) as proc, \
                Simulator(PlantSetup(seed=5)) as sim:
            # WHEN flown for 150 ticks, then stopped
            _fly_lockstep(sim, end, 150)
            _finish(proc)
    finally:
        link.close()
    # THEN the summary, written after the log, holds the ticks, the HIL counters and the
    # process's own peak memory (a Python process with numpy and pymavlink: tens of MiB)
    import json

    doc = json.loads(summary.read_text())
    assert doc["counters"]["sensors_answered"] == 150 and doc["ticks"] >= 150
    assert (tmp_path / "vehicle.csv").is_file()
    assert 10.0 < doc["peak_rss_mb"] < 300.0


def test_a_vehicle_that_never_hears_a_plant_does_not_report_a_good_flight():
    # GIVEN an armed vehicle sending to a UDP port where no plant listens
    from missions.processes import free_port

    with vehicle_process("--hil", f"udpout:127.0.0.1:{free_port()}", "--arm",
                         "--max-wall-s", "1") as proc:
        # WHEN it runs out its wall time with no HIL_SENSOR ever received
        _, err = proc.communicate(timeout=60)
    # THEN it exits 1 and its last line says the link never carried a sensor frame
    assert proc.returncode == 1, err
    last = err.strip().splitlines()[-1]
    assert "link lost" in last and "no HIL_SENSOR received" in last, last


def test_disarmed_vehicle_answers_zeros(tmp_path):
    # GIVEN a vehicle started without --arm
    server = open_transport("tcpin:127.0.0.1:0")
    link = MavLink(server, system_id=1, component_id=200)
    end = SimulatorEnd(link, policy="strict", reply_timeout_s=5.0)
    try:
        with vehicle_process("--hil", f"tcp:127.0.0.1:{server.local_address[1]}") as proc, \
                Simulator(PlantSetup(seed=4)) as sim:
            # WHEN flown for 50 ticks
            replies = _fly_lockstep(sim, end, 50)
            _finish(proc)
    finally:
        link.close()
    # THEN every answer is all zeros without the armed bit
    assert all(r.controls == (0.0,) * 16 and not r.armed for r in replies)


def test_truth_estimator_asks_the_plant_for_ground_truth_at_the_tick_rate():
    # GIVEN a vehicle with --estimator truth
    server = open_transport("tcpin:127.0.0.1:0")
    link = MavLink(server, system_id=1, component_id=200)
    end = SimulatorEnd(link, policy="strict", reply_timeout_s=5.0)
    try:
        with vehicle_process("--hil", f"tcp:127.0.0.1:{server.local_address[1]}", "--arm",
                             "--estimator", "truth") as proc, \
                Simulator(PlantSetup(seed=4)) as sim:
            _fly_lockstep(sim, end, 30)
            _finish(proc)
    finally:
        link.close()
    # THEN it sent COMMAND_LONG SET_MESSAGE_INTERVAL(HIL_STATE_QUATERNION, 1000 µs)
    cmds = [m for m in end.other_messages if m.get_type() == "COMMAND_LONG"]
    assert any(m.command == 511 and m.param1 == 115 and m.param2 == 1000 for m in cmds)


def test_serial_vehicle_flies_over_a_pty():
    # GIVEN a pseudo-terminal: the plant on the master, the vehicle on the slave device
    master = pty_pair()
    link = MavLink(master, system_id=1, component_id=200)
    end = SimulatorEnd(link, policy="strict", reply_timeout_s=5.0)
    try:
        with vehicle_process("--hil", f"{master.slave_path},921600", "--arm") as proc, \
                Simulator(PlantSetup(seed=4)) as sim:
            # WHEN 300 ticks are flown
            replies = _fly_lockstep(sim, end, 300)
            _finish(proc)
    finally:
        link.close()
    # THEN every tick is answered, armed
    assert len(replies) == 300 and all(r.armed for r in replies)
    assert np.isfinite([r.controls[0] for r in replies]).all()


@pytest.mark.parametrize("args, words", [
    (["--hil", "ftp:127.0.0.1:1"], ["ftp", "unknown scheme"]),
    (["--param", "ATT_KQ=-5"], ["ATT_KQ", "outside the allowed range"]),
    (["--param", "NOSUCH=1"], ["unknown parameter 'NOSUCH'"]),
])
def test_bad_arguments_exit_2_with_a_clear_message(args, words):
    # GIVEN a bad URL or parameter  WHEN the vehicle starts  THEN exit 2 naming the problem
    with vehicle_process(*args) as proc:
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 2
    for w in words:
        assert w in err


def _args(*argv: str):
    import argparse

    from missions import vehicle_cli as cli

    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    return p.parse_args(list(argv))


def test_mission_file_feeds_the_vehicle_setup_and_flags_win():
    # GIVEN the shipped flight test 1 (rough design, controller events) and explicit flags
    from missions import vehicle_cli as cli

    setup = cli.build_setup(_args("--mission", "flight-test-1", "--estimator", "truth",
                                  "--param", "MRAC_KE=40"))
    # THEN the design, the events and the parameters come from the mission, the flags win
    assert setup.design.inertia_kg_m2 == (3.9e-3, 3.9e-3, 7.2e-3)
    assert [type(e).__name__ for e in setup.events] == ["RollPulses", "AdaptationSwitch",
                                                        "RollPulses"]
    assert setup.param_overrides["ADAPTIVE"] == 0 and setup.param_overrides["MRAC_KE"] == 40.0
    assert setup.estimator == "truth" and setup.geometry == "paper"


def test_the_ground_links_default_to_px4s_api_and_gcs_ports():
    from missions.vehicle_cli import api_urls

    # GIVEN no --api THEN MAVSDK's 14540 and QGroundControl's 14550, as PX4 SITL does
    assert api_urls(None) == ["udpout:127.0.0.1:14540", "udpout:127.0.0.1:14550"]
    # AND --api none opens none, explicit URLs replace the defaults
    assert api_urls(["none"]) == []
    assert api_urls(["udpout:127.0.0.1:15000"]) == ["udpout:127.0.0.1:15000"]


def test_readable_now_sees_a_datagram_waiting_on_the_hil_socket():
    # GIVEN the vehicle's udpout HIL transport and the plant's udpin one
    from hil_bridge.transport import readable_now

    plant = open_transport("udpin:127.0.0.1:0")
    vehicle = open_transport(f"udpout:127.0.0.1:{plant.local_address[1]}")
    try:
        waiting = readable_now(vehicle)
        assert waiting is not None and not waiting()  # THEN nothing waits at first
        vehicle.send(b"hello")  # WHEN the plant learns the vehicle and answers
        deadline = time.monotonic() + 5.0
        while not plant.recv(0.05):
            assert time.monotonic() < deadline
        plant.send(b"frame")
        deadline = time.monotonic() + 5.0
        while not waiting():  # THEN the vehicle's socket is seen readable, without a read
            assert time.monotonic() < deadline, "the datagram never showed"
        assert vehicle.recv(0.5) == b"frame"
    finally:
        vehicle.close()
        plant.close()
