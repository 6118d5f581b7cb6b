"""Processor in the loop: the firmware on QEMU's emulated Cortex-M4F (mps2-an386) flown by the
plant over its HIL UART's pty, driven by MAVSDK over its ground UART's pty."""

from __future__ import annotations

import os
import random
import signal
import threading
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from missions.bench_qemu import short_mission
from missions.mission_file import load_mission
from missions.qemu_budget import read_console
from missions.qemu_vehicle import application_missing, run_on_qemu
from missions.runner import RunError, RunOptions, run_mission

pytestmark = pytest.mark.skipif(
    application_missing() is not None, reason=str(application_missing())
)


def _short(tmp_path, duration_s: float):
    return short_mission(tmp_path, duration_s)


def _options(out) -> RunOptions:
    return RunOptions(out_dir=out, gcs_url=None, progress=None, plots=False)


class _Flood:
    """Writes garbage chunks onto the HIL UART (beside the plant) until stopped. Each chunk is
    self-contained, so it never swallows a plant frame: random bytes without a start marker,
    a plant HIL_SENSOR with a wrong CRC, a HIL_SENSOR from a foreign system (id 77)."""

    def __init__(self, device: str, console_path, chunks: int = 10):
        self.device = device
        self.chunks = chunks  # then it stops, long before the flight's counters are read
        self.console_path = console_path
        self.stop = threading.Event()
        self.bad_crc = self.foreign = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _frame(self, sysid: int, rng: random.Random) -> bytes:
        mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=200)
        msg = mavlink2.MAVLink_hil_sensor_message(
            10**12, *(rng.uniform(-5, 5) for _ in range(9)), 1013.0, 0.0, 0.0, 20.0, 0x1FFF, 0
        )
        return bytearray(msg.pack(mav))

    def _run(self) -> None:
        rng = random.Random(5)
        # from the flight on: the firmware takes the first system it hears as its HIL peer
        while not self.stop.wait(0.1):
            if len(read_console(self.console_path)[0]) > 20:
                break
        fd = os.open(self.device, os.O_WRONLY | os.O_NOCTTY)
        try:
            while self.foreign < self.chunks and not self.stop.wait(0.2):
                junk = bytes(b for b in rng.randbytes(40) if b not in (0xFD, 0xFE))
                bad = self._frame(1, rng)
                bad[-1] ^= 0x5A
                try:
                    os.write(fd, junk + bytes(bad) + bytes(self._frame(77, rng)))
                except OSError:
                    return  # QEMU is gone (the run ended)
                self.bad_crc += 1
                self.foreign += 1
        finally:
            os.close(fd)


def test_garbage_on_the_hil_uart_is_counted_and_the_flight_goes_on(tmp_path):
    # GIVEN a short flight on the emulated board with a flood on its HIL UART from the first
    # ticks on: random bytes, frames with a wrong CRC and frames from a foreign system, every
    # 200 ms of wall time, 10 times (a flood still going when the board's counters are read
    # at the end would outrun them)
    mission = _short(tmp_path, 1.0)
    flood: list[_Flood] = []

    def start_flood(board):
        flood.append(_Flood(board.hil_device, board.console_path))
        flood[0].thread.start()

    try:
        result = run_on_qemu(mission, _options(tmp_path / "out"), on_start=start_flood)
    finally:
        flood[0].stop.set()
        flood[0].thread.join(timeout=10.0)
    # THEN the flight flew every tick to the end (nothing crashed, lockstep held)
    assert result.ok, result.verdict.line()
    assert result.metrics["ticks"] == round(mission.duration_s * mission.rate_hz)
    # AND the firmware counted the garbage in its own counters, reported over the ground UART
    # (SYS_STATUS: errors_count1 = HIL CRC and parse errors, errors_count3 = foreign systems)
    status = result.metrics["firmware_qemu"]["sys_status"]
    assert status is not None
    assert flood[0].bad_crc >= 5
    assert status["errors_count1"] >= flood[0].bad_crc
    assert status["errors_count3"] >= flood[0].foreign
    # AND the board's UART rings kept up with it
    budget = result.metrics["firmware_qemu"]["budget"]
    assert budget["rx_dropped_hil"] == budget["rx_dropped_ground"] == 0


def test_a_killed_qemu_ends_the_run_naming_the_vehicle(tmp_path):
    # GIVEN a flight on the emulated board, and QEMU killed once the flight is under way
    mission = _short(tmp_path, 3.0)
    out = tmp_path / "out"

    def kill_when_flying(board):
        def watch():
            deadline = time.monotonic() + 300.0
            while time.monotonic() < deadline and board.poll() is None:
                ticks, _ = read_console(board.console_path)
                if len(ticks) > 300:  # the flight is flying (boot frames are few)
                    os.kill(board.pid, signal.SIGKILL)
                    return
                time.sleep(0.2)

        threading.Thread(target=watch, daemon=True).start()

    # WHEN the run goes on
    with pytest.raises(RunError) as err:
        run_on_qemu(mission, _options(out), on_start=kill_when_flying)
    # THEN it ends with a message naming the vehicle and how it ended
    text = str(err.value)
    assert "firmware on QEMU mps2-an386" in text
    assert "killed by SIGKILL" in text
    # AND the outputs written so far are readable: the HIL tlog up to its last frame
    log = mavutil.mavlink_connection(str(out / "flight.tlog"))
    kinds = set()
    while (msg := log.recv_match()) is not None:
        kinds.add(msg.get_type())
    assert {"HIL_SENSOR", "HIL_ACTUATOR_CONTROLS"} <= kinds
    assert (out / "console.txt").stat().st_size > 0


PIL_FLIGHTS = os.environ.get("QUADHIL_PIL_FLIGHTS") == "1"
BOUNDS = {"overshoot_pp": 1.0, "rise_s": 0.005, "error_deg": 0.3}


@pytest.mark.slow
@pytest.mark.skipif(
    not PIL_FLIGHTS,
    reason="QUADHIL_PIL_FLIGHTS=1 flies flight tests 1 and 2 on the emulated board (not set by "
    ".ci/run: at 0.02-0.3x real time they take 1-12 min each)",
)
@pytest.mark.parametrize("name", ["flight-test-1", "flight-test-2"])
def test_the_emulated_board_flies_the_flight_test_as_the_host_build(name, tmp_path):
    mission = load_mission(name)
    # GIVEN the flight test flown by the firmware on the emulated Cortex-M4F over its UARTs,
    # MAVSDK setting the parameters, uploading the events and arming over the ground UART
    pil = run_on_qemu(mission, _options(tmp_path / "pil"))
    # AND by the host build of the same firmware (SIL) over a pty
    sil = run_mission(
        mission,
        RunOptions(out_dir=tmp_path / "sil", gcs_url=None, progress=None, plots=False,
                   vehicle_program="firmware"),
    )
    assert pil.ok, pil.verdict.line()
    assert sil.ok, sil.verdict.line()
    a, b = sil.metrics, pil.metrics
    # THEN the events the ground uploaded ran onboard: every pulse was flown
    assert len(a["steps"]) == len(b["steps"]) > 0
    # AND the figures agree within the bounds
    for x, y in zip(a["steps"], b["steps"], strict=True):
        assert abs(x["overshoot_pct"] - y["overshoot_pct"]) <= BOUNDS["overshoot_pp"]
        assert abs(x["rise_time_s"] - y["rise_time_s"]) <= BOUNDS["rise_s"]
    for x, y in zip(a["pulses"], b["pulses"], strict=True):
        assert abs(x["rms_vs_cmd_deg"] - y["rms_vs_cmd_deg"]) <= BOUNDS["error_deg"]
    # AND the worst tick fits 30 % of 1 ms at 200 MHz, the image 256 KiB flash / 64 KiB RAM
    fq = b["firmware_qemu"]
    assert fq["budget"]["share_cpi1_percent"] < 30.0
    assert fq["image"]["flash_bytes"] < 256 * 1024
    assert fq["image"]["ram_bytes"] < 64 * 1024
