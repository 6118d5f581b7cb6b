"""``quadhil plant`` as a process, flown by a stand-in for PX4 (raw TCP + pymavlink): the
HIL stream PX4 needs (fields_updated bits, mag/baro/GPS/ground-truth rates, strictly
increasing time_usec, SET_MESSAGE_INTERVAL), and the lockstep wait policies."""

from __future__ import annotations

import itertools
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from px4_fake import FakePx4

from hil_bridge.records import FIELDS_BARO, FIELDS_GYRO, FIELDS_IMU, FIELDS_MAG

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def plant_process():
    """Start ``quadhil plant`` on an ephemeral TCP port; yields (process, port); always
    stopped at the end."""
    procs: list[subprocess.Popen] = []

    def start(*args: str) -> tuple[subprocess.Popen, int, list[str]]:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        p = subprocess.Popen(
            [sys.executable, "-m", "missions.cli", "plant", "--hil", "tcpin:127.0.0.1:0", *args],
            cwd=ROOT, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
        )
        procs.append(p)
        lines = []
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            line = p.stderr.readline()
            if not line:
                break
            lines.append(line)
            m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
            if m:
                return p, int(m.group(1)), lines
        p.kill()
        raise AssertionError("plant did not start listening:\n" + "".join(lines))

    try:
        yield start
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(5)
            if p.stderr:
                p.stderr.close()


def _finish(p: subprocess.Popen, lines: list[str], timeout_s: float = 20.0) -> str:
    _, out = p.communicate(timeout=timeout_s)
    return "".join(lines) + (out or "")


def test_px4_as_tcp_client_gets_the_stream_it_needs(plant_process, tmp_path):
    # GIVEN the plant started for PX4 (--px4: 250 Hz, px4 policy, quad-X) for 2 s of mission
    # WHEN a PX4 stand-in connects as TCP client, sends HEARTBEAT and SET_MESSAGE_INTERVAL
    # (115 every 5000 µs) and answers each HIL_SENSOR with mode 129, flags 1
    # THEN HIL_SENSOR comes every 4000 µs (strictly increasing) with IMU bits always, mag at
    # 100 Hz, baro (with temperature) at 50 Hz, HIL_GPS at 10 Hz, HIL_STATE_QUATERNION at
    # 200 Hz, the request is acknowledged, and the plant ends cleanly printing its counters
    summary = tmp_path / "summary.json"
    p, port, lines = plant_process("--px4", "--duration-s", "2", "--seed", "3",
                                   "--summary-json", str(summary))
    px4 = FakePx4(port)
    try:
        px4.hello()
        seen = px4.fly(answer_until=10**9, motor=0.0, stop_after_s=20.0)
    finally:
        px4.close()
    text = _finish(p, lines)
    assert p.returncode == 0, text
    doc = json.loads(summary.read_text())
    # the boot ticks px4's policy sends before the first reply (the clock runs: usually
    # none here, one or two on a loaded host), then 2 s of flight
    boot = doc["boot_ticks"]
    assert boot <= 5, boot
    times = [m.time_usec for m in seen.sensors]
    assert len(times) == 500 + boot and times[0] == 4000
    assert all(b - a == 4000 for a, b in itertools.pairwise(times))
    fields = [m.fields_updated for m in seen.sensors]
    assert all(f & FIELDS_IMU == FIELDS_IMU for f in fields)
    assert FIELDS_IMU == 0b111 | FIELDS_GYRO
    flight = seen.sensors[boot:]
    mag = [m for m in flight if m.fields_updated & FIELDS_MAG == FIELDS_MAG]
    baro = [m for m in flight if m.fields_updated & FIELDS_BARO == FIELDS_BARO]
    assert abs(len(mag) - 200) <= 1 and abs(len(baro) - 100) <= 1  # 2 s at 100 and 50 Hz
    assert all(300 < m.abs_pressure < 1100 and 0 < m.temperature < 30 for m in baro)
    assert all(0.3 < (m.xmag**2 + m.ymag**2 + m.zmag**2) ** 0.5 < 0.6 for m in mag)
    assert all(abs(m.zacc + 9.81) < 0.5 for m in seen.sensors)  # on the ground, level
    assert 20 <= len(seen.gps) <= 21 and all(g.fix_type == 3 and g.satellites_visible >= 6
                                             for g in seen.gps)
    assert abs(seen.gps[0].lat / 1e7 - 47.397742) < 1e-4
    assert 400 <= len(seen.truth) <= 400 + boot
    assert [(a.command, a.result) for a in seen.acks] == [(511, 0)]
    assert "ended (duration)" in text
    # AND the summary names the ticks and the process's own peak memory (tens of MiB)
    assert doc["ended"] == "duration" and doc["flight_ticks"] == 500
    assert 10.0 < doc["peak_rss_mb"] < 300.0


def test_px4_policy_holds_the_last_command_when_replies_stop(plant_process):
    # GIVEN the plant with --policy px4 (10 ms hold) for 1 s of mission WHEN the stand-in
    # answers 20 frames and then never again THEN the plant does not deadlock: sensor frames
    # keep coming with increasing time until the mission ends, missing replies counted
    p, port, lines = plant_process("--px4", "--duration-s", "1")
    px4 = FakePx4(port)
    t0 = time.monotonic()
    try:
        px4.hello()
        seen = px4.fly(answer_until=20, stop_after_s=20.0)
    finally:
        px4.close()
    text = _finish(p, lines)
    assert p.returncode == 0, text
    times = [m.time_usec for m in seen.sensors]
    assert len(times) == 250 and all(b > a for a, b in itertools.pairwise(times))
    assert time.monotonic() - t0 < 15.0
    assert re.search(r"missing_replies 23\d", text), text


def test_strict_policy_stops_naming_the_tick_when_no_reply_comes(plant_process):
    # GIVEN the strict policy with a 0.3 s reply timeout WHEN the peer answers 5 frames then
    # stops THEN the plant exits with status 1 and an error naming the tick it waited for
    p, port, lines = plant_process("--policy", "strict", "--rate-hz", "250",
                                   "--reply-timeout-s", "0.3", "--duration-s", "5")
    px4 = FakePx4(port)
    try:
        seen = px4.fly(answer_until=5, stop_after_s=5.0)
    finally:
        px4.close()
    text = _finish(p, lines)
    assert p.returncode == 1, text
    assert "no HIL_ACTUATOR_CONTROLS answering tick 5" in text
    # AND until then it sent tick 5 again and again (a lost datagram would have been made
    # good), the same time_usec every time
    times = [m.time_usec for m in seen.sensors]
    assert len(set(times)) == 6 and len(times) > 6 and set(times[6:]) == {times[5]}


@pytest.mark.parametrize("policy", ["px4", "strict"])
def test_boot_phase_holds_the_vehicle_until_the_first_reply(plant_process, policy):
    # GIVEN a peer that answers nothing for its first 0.3 s (booting) WHEN the plant waits
    # THEN px4: held ticks run on the wall clock at 250 Hz (about 75 distinct time_usec, the
    # vehicle still: accel −g); strict: tick 0's frames are re-sent unchanged every 20 ms;
    # either way lockstep then runs the full mission from the first reply
    p, port, lines = plant_process("--policy", policy, "--rate-hz", "250", "--start", "ground",
                                   "--duration-s", "0.2")
    px4 = FakePx4(port)
    try:
        seen = px4.fly(answer_until=10**9, silent_first_s=0.3, stop_after_s=10.0)
    finally:
        px4.close()
    text = _finish(p, lines)
    assert p.returncode == 0, text
    times = [m.time_usec for m in seen.sensors]
    distinct = sorted(set(times))
    if policy == "px4":
        boot = len(distinct) - 50
        assert 40 <= boot <= 120, boot
        assert all(abs(m.zacc + 9.81) < 0.5 for m in seen.sensors[:boot])
    else:
        assert times[:5] == [4000] * 5 and 8 <= times.count(4000) <= 30
        assert distinct == [4000 * (k + 1) for k in range(50)]
    assert "ended (duration)" in text


def test_garbage_on_the_link_is_counted_and_skipped(plant_process):
    # GIVEN a running lockstep flight WHEN the peer sends garbage bytes between its replies
    # THEN the run completes and the counters show the skipped bytes
    p, port, lines = plant_process("--px4", "--duration-s", "0.2")
    px4 = FakePx4(port)
    try:
        px4.sock.sendall(b"\x00\x01garbage\xfd\x09\x00\x00")
        seen = px4.fly(answer_until=10**9, stop_after_s=10.0)
    finally:
        px4.close()
    text = _finish(p, lines)
    assert p.returncode == 0, text
    # 50 ticks of flight, plus the boot frames px4's policy sends (the clock runs until the
    # first reply: 0 here usually, 2 seen once on a loaded host)
    assert 50 <= len(seen.sensors) <= 55, len(seen.sensors)
    assert "bytes_skipped" in text


def test_bad_arguments_are_named():
    # GIVEN a bad link string, a bad value, or a serial baud rate too low for 1 kHz HIL
    # WHEN the plant starts THEN it exits 2 naming what is wrong
    for args, fragment in ((["--hil", "tcpx:1:2"], "tcpx"),
                           (["--rate-hz", "333"], "rate_hz = 333"),
                           (["--reply-timeout-s", "0"], "--reply-timeout-s"),
                           (["--spin-us", "-5"], "--spin-us"),
                           (["--hil", "/dev/ttyNONE0,115200"], "highest sensor rate that fits")):
        r = subprocess.run([sys.executable, "-m", "missions.cli", "plant", *args], cwd=ROOT,
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and fragment in r.stderr, r.stderr



def test_a_real_time_flight_whose_link_is_lost_exits_1_naming_it_last(plant_process, tmp_path):
    # GIVEN a real-time plant (0.2 s link-loss time, 1.5 s of mission) WHEN its peer answers
    # 100 frames and then falls silent: the rotors stop and the vehicle falls
    summary = tmp_path / "summary.json"
    p, port, lines = plant_process("--mode", "realtime", "--rate-hz", "250", "--duration-s",
                                   "1.5", "--link-loss-s", "0.2", "--summary-json", str(summary))
    px4 = FakePx4(port)
    try:
        px4.fly(answer_until=100, motor=0.6, stop_after_s=10.0)
    finally:
        px4.close()
    text = _finish(p, lines)
    # THEN the plant exits 1, its last line and its summary say "link lost" with the time
    assert p.returncode == 1, text
    assert text.strip().splitlines()[-1].startswith("quadhil plant: flight link lost at t = ")
    verdict = json.loads(summary.read_text())["verdict"]
    assert verdict["status"] == "link lost" and 0.3 < verdict["t_s"] < 1.5


def test_sigterm_ends_a_flight_with_its_logs_and_summary_written(plant_process, tmp_path):
    # GIVEN a lockstep plant with logs, resting on the ground, its peer answering every frame
    import signal
    import threading

    log, summary = tmp_path / "plant.csv", tmp_path / "summary.json"
    p, port, lines = plant_process("--duration-s", "60", "--rate-hz", "250", "--start", "ground",
                                   "--log", str(log), "--summary-json", str(summary))
    px4 = FakePx4(port)
    flying = threading.Thread(target=px4.fly, kwargs={"answer_until": 10**9, "motor": 0.0,
                                                      "stop_after_s": 30.0})
    flying.start()
    try:
        deadline = time.monotonic() + 20
        while len(px4.seen.sensors) < 300:  # well into the flight
            assert time.monotonic() < deadline and p.poll() is None, "no flight"
            time.sleep(0.02)
        # WHEN it gets SIGTERM
        p.send_signal(signal.SIGTERM)
        text = _finish(p, lines)
    finally:
        flying.join(30)
        px4.close()
    # THEN it exits 143 with plant.csv and the summary written, the verdict "aborted"
    assert p.returncode == 143, text
    rows = log.read_text().splitlines()
    assert rows[0].startswith("t_us,") and len(rows) > 250
    doc = json.loads(summary.read_text())
    assert doc["verdict"]["status"] == "aborted" and "SIGTERM" in doc["verdict"]["reason"]
    assert doc["ticks"] == len(rows) - 1
    assert text.strip().splitlines()[-1].startswith("quadhil plant: flight aborted")
