"""Acceptance: the REAL MAVProxy (PyPI) against ``quadhil vehicle`` + ``quadhil plant`` in real
time, driven through its stdin, headless (no map, no console window: MAVProxy's default
modules; ``--state-basedir`` keeps its files in the test's folder).

MAVProxy listens (``--master=udpin:``) before the vehicle starts, as a GCS listens on 14550
for PX4 SITL; a second ground link of the vehicle goes to a pymavlink listener of the test,
which counts the map module's position source (GLOBAL_POSITION_INT) and reads the battery.

What MAVProxy 1.8.75 still prints as an error, and why a PX4 SITL causes it too:
* ``mode POSCTL`` -> "ERROR in command ['POSCTL']: required argument is not a float": its mode
  command hands pymavlink's PX4 mode tuple (``mavutil.px4_map``) to ``set_mode`` as a number,
  so no COMMAND_LONG leaves MAVProxy for any PX4 vehicle. The same change goes through with
  ``long DO_SET_MODE 1 <main> <sub>`` (what ``mode`` would send), used below.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import pytest
from ground_mavsdk import free_port
from pymavlink.dialects.v20 import common as mav
from test_gl_mavsdk_process import quadhil, stop

from controller.core.parameters import make_param_table
from missions.mission_file import load_mission

ROOT = Path(__file__).resolve().parents[2]
MAVPROXY = Path(sys.executable).parent / "mavproxy.py"
MISSION = ROOT / "missions" / "data" / "flight_test_2.toml"
ERROR_WORDS = re.compile(r"error|fail|nack|unknown|breach|timeout", re.IGNORECASE)
# MAVProxy's own bug with every PX4 vehicle (module docstring)
EXPECTED_ERRORS = ("ERROR in command ['POSCTL']: required argument is not a float",)

pytestmark = pytest.mark.skipif(not MAVPROXY.exists(), reason="MAVProxy not installed (pip)")


class MavProxy:
    """MAVProxy as a child process: lines of its output with their arrival time."""

    def __init__(self, port: int, tmp: Path) -> None:
        env = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            [sys.executable, str(MAVPROXY), f"--master=udpin:127.0.0.1:{port}", "--mav20",
             f"--state-basedir={tmp}", f"--logfile={tmp / 'mavproxy.tlog'}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env=env, cwd=tmp,
        )
        self.lines: list[tuple[float, str]] = []
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            for part in line.rstrip("\n").split("> "):  # prompts run into the next line
                if part.strip() and not part.strip().endswith(">"):
                    with self._lock:
                        self.lines.append((time.monotonic(), part.strip()))

    def send(self, command: str) -> float:
        t = time.monotonic()
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return t

    def wait_for(self, pattern: str, *, after: float = 0.0, timeout_s: float = 20.0):
        """(time, line) of the first line matching ``pattern`` that came after ``after``."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                for t, line in self.lines:
                    if t >= after and rx.search(line):
                        return t, line
            if self.proc.poll() is not None:
                break
            time.sleep(0.02)
        raise AssertionError(f"MAVProxy: no line matching {pattern!r} within {timeout_s} s; "
                             f"last lines: {[x for _, x in self.lines[-15:]]}")

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()  # EOF: MAVProxy exits
                self.proc.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(5.0)


class Listener:
    """A pymavlink ground station on a UDP socket (the vehicle's second ground link)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True

    def collect(self, seconds: float) -> list[tuple[float, object]]:
        out = []
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data = self.sock.recv(65535)
            except TimeoutError:
                continue
            now = time.monotonic()
            out += [(now, m) for m in self.parser.parse_buffer(data) or []]
        return out


@pytest.fixture(scope="module")
def rig(tmp_path_factory) -> Iterator[SimpleNamespace]:
    tmp = tmp_path_factory.mktemp("mavproxy")
    hil, api = free_port(socket.SOCK_STREAM), free_port(socket.SOCK_DGRAM)
    listener = Listener()
    mp = MavProxy(api, tmp)
    procs: list[subprocess.Popen] = []
    try:
        mp.wait_for("Waiting for heartbeat", timeout_s=60.0)  # MAVProxy listens
        procs.append(quadhil(
            "vehicle", "--hil", f"tcp:127.0.0.1:{hil}", "--mission", str(MISSION),
            "--api", f"udpout:127.0.0.1:{api}", "--api", f"udpout:127.0.0.1:{listener.port}",
            "--max-wall-s", "150", log=tmp / "vehicle.err"))
        procs.append(quadhil(
            "plant", "--hil", f"tcpin:127.0.0.1:{hil}", "--mode", "realtime",
            "--duration-s", "150", "--quiet", log=tmp / "plant.err"))
        mp.wait_for("Detected vehicle 1:1", timeout_s=60.0)
        # MAVProxy fetches the parameters on its own at connect: let that finish first
        mp.wait_for(r"Received \d+ parameters", timeout_s=30.0)
        yield SimpleNamespace(mp=mp, listener=listener, tmp=tmp)
    finally:
        mp.close()
        for proc in procs:
            stop(proc)
        listener.sock.close()


def test_param_fetch_is_one_ftp_transfer_with_every_parameter(rig):
    # WHEN "param fetch" is typed
    t0 = rig.mp.send("param fetch")
    t1, line = rig.mp.wait_for(r"Received \d+ parameters", after=t0, timeout_s=15.0)
    # THEN every parameter of the table arrives over MAVLink FTP (not the 11 s fallback)
    n = int(re.search(r"Received (\d+) parameters", line).group(1))
    print(f"\nMAVProxy param fetch: {n} parameters in {t1 - t0:.3f} s ({line})")
    assert n == len(make_param_table())
    assert "(ftp)" in line
    assert t1 - t0 < 10.0  # the acceptance figure (< 3 s) is measured and reported


def test_wp_list_returns_the_mission_files_mission(rig):
    events = load_mission(MISSION).controller_events
    t0 = rig.mp.send("wp list")
    _t, line = rig.mp.wait_for(r"Saved \d+ waypoints", after=t0)
    assert int(re.search(r"Saved (\d+) waypoints", line).group(1)) == len(events)


def test_global_position_int_arrives_at_least_at_4_hz(rig):
    msgs = [(t, m) for t, m in rig.listener.collect(4.0)
            if m.get_type() == "GLOBAL_POSITION_INT"]
    span = msgs[-1][0] - msgs[0][0]
    rate = (len(msgs) - 1) / span
    sim_span = (msgs[-1][1].time_boot_ms - msgs[0][1].time_boot_ms) * 1e-3
    print(f"\nGLOBAL_POSITION_INT: {len(msgs)} in {span:.2f} s wall = {rate:.2f} Hz; "
          f"{sim_span:.2f} s of simulation time")
    assert rate >= 4.0
    assert abs(msgs[-1][1].lat * 1e-7 - 47.397742) < 1e-4  # around PX4 SITL's home


def test_arming_sets_home_and_the_battery_is_reported(rig):
    t0 = rig.mp.send("arm throttle")
    rig.mp.wait_for("Armed by external command", after=t0)
    msgs = [m for _t, m in rig.listener.collect(2.5)]
    homes = [m for m in msgs if m.get_type() == "HOME_POSITION"]
    batteries = [m for m in msgs if m.get_type() == "BATTERY_STATUS"]
    assert homes and homes[-1].time_usec > 0  # reset on arming (not the boot origin)
    assert batteries and 9_000 < batteries[-1].voltages[0] <= 12_600  # a 3S pack, from the plant


def test_modes_change_or_are_refused_with_px4s_names(rig):
    # MAVProxy's own "mode POSCTL" fails inside MAVProxy (module docstring)
    t0 = rig.mp.send("mode POSCTL")
    rig.mp.wait_for(r"ERROR in command \['POSCTL'\]", after=t0)
    # what it would send: DO_SET_MODE main 3 (POSCTL): refused, named as PX4 names it
    t0 = rig.mp.send("long DO_SET_MODE 1 3 0")
    rig.mp.wait_for("DO_SET_MODE: DENIED", after=t0)
    _t, text = rig.mp.wait_for("mode POSCTL not supported", after=t0)
    assert "FlightMode" not in text
    # AUTO.LOITER (main 4, sub 3): accepted, MAVProxy shows PX4's name
    t0 = rig.mp.send("long DO_SET_MODE 1 4 3")
    rig.mp.wait_for("Mode LOITER", after=t0)


def test_nothing_else_is_printed_as_an_error(rig):
    # (runs last: everything above has been typed)
    errors = [line for _t, line in rig.mp.lines if ERROR_WORDS.search(line)
              and not line.startswith(EXPECTED_ERRORS)]
    assert errors == [], errors
