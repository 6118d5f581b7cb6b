"""A flood of COMMAND_LONGs on the ground link during a real-time flight: the HIL link comes
first, refusals are counted and reported once a second."""

from __future__ import annotations

import json
import subprocess
import sys

from realtime_rig import fly, free_port
from test_reliability_flood import MISSION

GCS_FLOOD = r"""
import socket, sys, time
from pymavlink.dialects.v20 import common as mav
port, rate, seconds = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", port))
s.settimeout(60)
_, vehicle = s.recvfrom(4096)  # the vehicle's first HEARTBEAT: where it listens
print("ready", flush=True)
m = mav.MAVLink(None, 245, 190)
# ARM_DISARM with param1 not 0 or 1: refused every time (each one different: no duplicate)
frames = [mav.MAVLink_command_long_message(1, 1, 400, 0, 2.0 + k, 0, 0, 0, 0, 0, 0).pack(m)
          for k in range(1000)]
s.setblocking(False)
n, start = 0, time.perf_counter()
while (now := time.perf_counter()) - start < seconds:
    due = int((now - start) * rate) - n
    for _ in range(max(0, min(due, 100))):
        try:
            s.sendto(frames[n % 1000], vehicle)
        except OSError:
            pass
        n += 1
    try:
        while True:
            s.recv(65535)  # the vehicle's answers: read and thrown away
    except OSError:
        pass
    if due <= 0:
        time.sleep(0.0005)
print(n, time.perf_counter() - start, flush=True)
"""

FLOOD_HZ = 10_000


def test_a_command_flood_on_the_ground_link_leaves_the_flight_as_it_was(tmp_path):
    # GIVEN the same real-time flight twice, the vehicle's ground link at a GCS port: quiet,
    # then with 10,000 refused COMMAND_LONGs a second from that GCS for the whole flight
    quiet = fly(tmp_path, "quiet", MISSION, vehicle_args=("--api", "none"))
    gport = free_port()
    summary = tmp_path / "vehicle_summary.json"
    gcs = subprocess.Popen(
        [sys.executable, "-c", GCS_FLOOD, str(gport), str(FLOOD_HZ), "4.0"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        loud = fly(
            tmp_path,
            "loud",
            MISSION,
            vehicle_args=("--api", f"udpout:127.0.0.1:{gport}", "--summary-json", str(summary)),
        )
        out, _ = gcs.communicate(timeout=60)
    finally:
        if gcs.poll() is None:
            gcs.kill()
            gcs.wait(5)
    lines = out.split("\n")
    assert lines[0] == "ready", out
    n, secs = int(lines[1].split()[0]), float(lines[1].split()[1])
    ground = json.loads(summary.read_text())["ground"]
    print(
        f"command flood: {n} in {secs:.2f} s = {n / secs:.0f}/s; refused "
        f"{ground['commands_refused']}, statustexts {ground['statustexts']}, suppressed "
        f"{ground['warnings_suppressed']}; rms "
        f"error vs q_c {quiet.rms_error_vs_cmd_deg():.3f} quiet, "
        f"{loud.rms_error_vs_cmd_deg():.3f} flooded"
    )
    # THEN both fly the whole mission, ok, the tracking error within 1° of the quiet flight's
    for f in (quiet, loud):
        assert f.summary["verdict"]["status"] == "ok", f.plant
        assert f.summary["link_losses"] == 0
    assert abs(loud.rms_error_vs_cmd_deg() - quiet.rms_error_vs_cmd_deg()) < 1.0
    # AND the refusals were counted, reported a few times (once a second), not each one
    assert ground["commands_refused"] > 1000
    assert ground["commands_refused"] == ground["commands"]
    assert ground["warnings_suppressed"] >= ground["commands_refused"] - 20
    assert ground["statustexts"] <= 20
