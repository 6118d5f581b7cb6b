"""quadhil-fw, the host build of the firmware, as a program: its ground link driven by the
real MAVSDK (parameters, mission, arming, the adaptation switch), and bad input on both of its
links counted and skipped (serial ptys written frame by frame from here)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from controller.core.parameters import PARAM_SPECS
from missions import fw_vehicle
from missions.firmware_build import c_compiler
from missions.mavsdk_driver import VehicleDriver
from missions.mission_file import load_mission
from missions.processes import free_port


@pytest.fixture(scope="module")
def program():
    if c_compiler() is None:
        pytest.skip("no C compiler ($CC or cc): the firmware cannot be built")
    return fw_vehicle.build_host()


def _start(program, *args, counters):
    return subprocess.Popen(
        [str(program), *args, "--counters", str(counters)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(proc, counters) -> dict:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
        raise AssertionError("quadhil-fw did not stop on SIGTERM within 10 s") from None
    assert proc.returncode == 0, proc.stderr.read()
    return json.loads(counters.read_text())


def test_mavsdk_sets_parameters_uploads_the_mission_and_arms_the_firmware(program, tmp_path):
    from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
    from mavsdk.plugins.param import ParamError

    # GIVEN the firmware with its ground link towards the runner's MAVSDK driver (no plant)
    port = free_port()
    counters = tmp_path / "counters.json"
    proc = _start(program, "--hil", f"udpin:127.0.0.1:{free_port()}",
                  "--ground", f"udpout:127.0.0.1:{port}", counters=counters)  # fmt: skip
    items = load_mission("flight-test-1").mission_items()
    try:
        with VehicleDriver(f"udpin://127.0.0.1:{port}", connect_timeout_s=10.0) as drv:
            par = drv.param
            # WHEN parameters are read and set: THEN the table is the Python vehicle's
            assert par.get_param_float("ATT_KQ") == pytest.approx(300.0)
            drv.set_params({"ATT_KQ": 250.0, "ADAPTIVE": 1}, {"ATT_KQ": "float", "ADAPTIVE": "int"})
            with pytest.raises(ParamError):  # out of range: refused, the old value stays
                par.set_param_float("ATT_KQ", 1e9)
            assert par.get_param_float("ATT_KQ") == pytest.approx(250.0)
            every = par.get_all_params()
            names = {p.name for p in every.float_params} | {p.name for p in every.int_params}
            assert names == {s.name for s in PARAM_SPECS}
            # WHEN the mission of flight test 1 is uploaded: THEN it downloads unchanged
            drv.upload_mission(items)
            back = drv.mission.download_mission()
            assert [(b.command, b.x, b.param1) for b in back] == [
                (it.command, it.x, pytest.approx(it.param1)) for it in items
            ]
            # WHEN it is armed and the adaptation switched off by command: THEN both take
            drv.arm()
            fields = {"target_system": 1, "target_component": 1, "command": 31012,
                      "confirmation": 0, "param1": 0, "param2": 0, "param3": 0, "param4": 0,
                      "param5": 0, "param6": 0, "param7": 0}  # fmt: skip
            ack = MavlinkDirect(drv.system).send_command(
                MavlinkMessage("COMMAND_LONG", 245, 190, 1, 1, json.dumps(fields))
            )
            assert json.loads(ack.fields_json)["result"] == mav.MAV_RESULT_ACCEPTED
            assert par.get_param_int("ADAPTIVE") == 0
            drv.action.disarm()
    finally:
        c = _stop(proc, counters)
    assert c["params_set"] >= 2 and c["params_rejected"] >= 1  # MAVSDK tries 6 times
    assert c["mission_items_in"] == len(items) and c["mission_rejected"] == 0
    assert c["ground"]["crc_errors"] == c["ground"]["foreign_system"] == 0


def _frame(msg, sysid, compid) -> bytes:
    return msg.pack(mav.MAVLink(None, srcSystem=sysid, srcComponent=compid))


def _sensor(t_us: int) -> mav.MAVLink_message:
    return mav.MAVLink_hil_sensor_message(
        t_us, 0.0, 0.0, -9.80665, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4, 955.0, 0.0, 488.0, 15.0, 0x1FFF, 0
    )


def test_bad_input_on_both_links_is_counted_and_skipped(program, tmp_path):
    # GIVEN the firmware on two serial ptys, its HIL peer system 1 and ground peer 245
    hil_m, hil_s = os.openpty()
    gnd_m, gnd_s = os.openpty()
    counters = tmp_path / "counters.json"
    proc = _start(
        program,
        "--hil",
        f"{os.ttyname(hil_s)},2000000",
        "--ground",
        f"{os.ttyname(gnd_s)},2000000",
        counters=counters,
    )
    pad = bytes(280)  # ends whatever frame the parser believed it was in
    n, replies = 40, bytearray()
    try:
        time.sleep(0.3)
        os.write(gnd_m, _frame(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), 245, 190))
        for k in range(n):
            # WHEN each good frame comes with garbage, a wrong checksum, a truncated frame
            # and a frame from another system, on both links
            good = _frame(_sensor(1000 * (k + 1)), 1, 200)
            bad_crc = bytearray(good)
            bad_crc[-1] ^= 0xFF
            foreign = _frame(_sensor(1000 * (k + 1)), 77, 200)
            stream = (
                bytes([0x55, 0xFD, 0x13])
                + pad
                + bytes(bad_crc)
                + pad
                + good[:30]
                + pad
                + foreign
                + good
            )
            os.write(hil_m, stream)
            ping = _frame(mav.MAVLink_ping_message(k, k, 0, 0), 245, 190)
            cmd = _frame(mav.MAVLink_command_long_message(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0), 9, 1)
            os.write(
                gnd_m,
                bytes([0xFD, 0x01]) + pad + ping[:-1] + bytes([ping[-1] ^ 1]) + pad + cmd + ping,
            )
            deadline = time.monotonic() + 5.0
            while replies.count(b"\xfd") < k + 1 and time.monotonic() < deadline:
                try:
                    replies += os.read(hil_m, 4096)
                except BlockingIOError:
                    time.sleep(0.001)
    finally:
        c = _stop(proc, counters)
        for fd in (hil_m, hil_s, gnd_m, gnd_s):
            os.close(fd)
    # THEN every good frame was taken, every bad one counted and none acted on
    assert c["sensor_frames"] == n and c["duplicate_sensor"] == 0
    assert c["hil"]["frames_in"] == n
    assert c["hil"]["foreign_system"] == n and c["ground"]["foreign_system"] == n
    assert c["hil"]["crc_errors"] >= 2 * n and c["ground"]["crc_errors"] >= n
    assert c["ground"]["frames_in"] == n + 1
    assert c["commands"] == 0  # the foreign system's ARM was never executed


def _read_until(fd, parser, want, timeout_s: float):
    """Messages parsed from fd until ``want(msg)`` holds (None after timeout_s)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            data = os.read(fd, 4096)
        except BlockingIOError:
            time.sleep(0.005)
            continue
        for msg in parser.parse_buffer(data) or []:
            if want(msg):
                return msg
    return None


def test_a_silent_hil_link_disarms_the_firmware_and_says_so(program, tmp_path):
    # GIVEN the firmware armed over its ground link, flying sensor frames with a 0.2 s timeout
    hil_m, hil_s = os.openpty()
    gnd_m, gnd_s = os.openpty()
    for fd in (hil_m, gnd_m):
        os.set_blocking(fd, False)
    counters = tmp_path / "counters.json"
    proc = _start(program, "--hil", f"{os.ttyname(hil_s)},2000000", "--link-timeout-s", "0.2",
                  "--ground", f"{os.ttyname(gnd_s)},2000000", counters=counters)  # fmt: skip
    hil, gnd = mav.MAVLink(None), mav.MAVLink(None)
    try:
        time.sleep(0.3)
        os.write(gnd_m, _frame(mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                               245, 190))  # fmt: skip
        assert _read_until(gnd_m, gnd, lambda m: m.get_type() == "COMMAND_ACK", 10.0)
        for k in range(5):
            os.write(hil_m, _frame(_sensor(1000 * (k + 1)), 1, 200))
            reply = _read_until(hil_m, hil, lambda m: m.get_type() == "HIL_ACTUATOR_CONTROLS", 10)
            assert reply is not None and reply.mode & 128  # armed
        # WHEN no sensor frame follows
        text = _read_until(gnd_m, gnd, lambda m: m.get_type() == "STATUSTEXT", 10.0)
        # THEN it disarms and tells the ground, once
        assert text is not None and "HIL link lost" in text.text and "disarmed" in text.text
        beat = _read_until(gnd_m, gnd, lambda m: m.get_type() == "HEARTBEAT", 10.0)
        assert beat is not None and not beat.base_mode & 128
    finally:
        c = _stop(proc, counters)
        for fd in (hil_m, hil_s, gnd_m, gnd_s):
            os.close(fd)
    assert c["links_lost"] == 1 and c["sensor_frames"] == 5
