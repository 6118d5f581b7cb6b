"""The mps2-an386 board under QEMU, through its self-test application (board interface only):
both UARTs interrupt-driven, the FPU, the SysTick clock and the instruction-counting budget."""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
import tty

import numpy as np
import pytest
from qemu_pty_io import PtyEnd

from missions.qemu_board import QemuBoard, QemuBoardError, build_image, wait_for_console
from missions.qemu_budget import cycles_to_instructions, read_console

SHIFT = 5


@pytest.fixture(scope="module")
def selftest_image(tmp_path_factory):
    return build_image("mps2-selftest", tmp_path_factory.mktemp("mps2") / "build")


@pytest.fixture
def board(selftest_image, tmp_path):
    with QemuBoard(selftest_image, tmp_path / "console.txt", icount_shift=SHIFT) as qemu:
        hil, ground = PtyEnd(qemu.hil_device), PtyEnd(qemu.ground_device)
        # the application greets once QEMU sees our end of the ground pty
        assert ground.read_line(timeout_s=20.0) == "READY"
        yield qemu, hil, ground
        hil.close()
        ground.close()


def _command(ground: PtyEnd, letter: str) -> str:
    ground.write_all(letter.encode())
    return ground.read_line()


def test_fpu_arithmetic_is_ieee_single_precision(board, selftest_image):
    # GIVEN the probe's recurrence x <- sqrt(3x + 0.5) / (1 + x/8), 16 times from 1.25
    x = np.float32(1.25)
    for _ in range(16):
        x = np.sqrt(x * np.float32(3.0) + np.float32(0.5)) / (
            np.float32(1.0) + x * np.float32(0.125)
        )
    # WHEN the board computes it on its FPU (enabled through CPACR at reset: a disabled FPU
    # would fault on the first float instruction)
    _, _, ground = board
    reply = _command(ground, "f")
    # THEN the bits are those of IEEE float32, and the image used the hardware square root
    assert reply == f"F {np.array(x, dtype=np.float32).view(np.uint32):x}"
    disasm = subprocess.run(
        ["arm-none-eabi-objdump", "-d", str(selftest_image)], capture_output=True, text=True
    ).stdout
    assert "vsqrt.f32" in disasm


def test_tick_hooks_count_guest_instructions(board, tmp_path):
    # GIVEN busy loops of 50000 and 100000 iterations of two instructions (subs, bne), each
    # inside board_tick_begin/_end, under -icount shift=5 (32 ns a guest instruction)
    _, _, ground = board
    assert _command(ground, "b") == "K"
    assert _command(ground, "B") == "K"
    line = wait_for_console(tmp_path / "console.txt", "T ", timeout_s=10.0)
    assert line is not None
    ticks, _ = read_console(tmp_path / "console.txt")
    assert len(ticks) == 2
    # WHEN the console's SysTick cycles (25 MHz) are turned into instructions
    small, large = (cycles_to_instructions(c, SHIFT) for c in ticks)
    # THEN the difference is the 100000 extra loop instructions; besides the 1.25-instruction
    # resolution of one clock reading, only the SysTick interrupts (one a ms of virtual time,
    # ~10 instructions each, 3 more in the longer loop) may add to it
    assert 100_000 - 2 <= large - small <= 100_000 + 60
    assert 100_000 <= small <= 100_000 + 200  # 2 x 50000 plus the hooks' own clock reads


def test_clock_is_monotonic_and_spans_systick_wraps(board):
    # GIVEN the board clock read before and after a 200000-instruction loop (6.4 ms of
    # virtual time at 32 ns an instruction: six SysTick wraps of 1 ms)
    _, _, ground = board

    def micros() -> int:
        hi, lo = (int(v) for v in _command(ground, "m").split()[1:])
        return (hi << 32) | lo

    t0 = micros()
    assert _command(ground, "B") == "K"
    t1 = micros()
    t2 = micros()
    # THEN it never runs backwards and counts at least the loop's virtual time
    assert t1 - t0 >= 6400
    assert t2 >= t1


def _pty_capacity_bytes() -> int:
    """How many bytes this kernel's pseudo-terminal takes before a writer blocks."""
    master, slave = os.openpty()
    try:
        tty.setraw(slave)
        os.set_blocking(slave, False)
        n = 0
        with contextlib.suppress(BlockingIOError):
            while True:
                n += os.write(slave, bytes(1024))
        return n
    finally:
        os.close(master)
        os.close(slave)


def test_flood_on_ground_uart_does_not_stall_the_hil_uart(board):
    # GIVEN a flood of junk on the ground UART, larger than the pty holds, so the writer
    # blocks until the board has read it byte by byte
    _, hil, ground = board
    junk = bytes(range(0x40)) * (_pty_capacity_bytes() // 64 + 128)  # no command letter
    flood = threading.Thread(target=ground.write_all, args=(junk, 300.0), daemon=True)
    flood.start()
    # WHEN frames go back and forth on the HIL UART meanwhile
    frames = [bytes((i + k) % 256 for k in range(76)) for i in range(8)]
    for frame in frames:
        hil.write_all(frame)
        # THEN every frame comes back whole and in order while the ground burst goes on
        assert hil.read_exactly(len(frame), timeout_s=30.0) == frame
    assert flood.is_alive(), "the ground flood was over before the HIL exchange"


def test_missing_image_is_a_clear_error(tmp_path):
    with pytest.raises(QemuBoardError, match="no such firmware image"):
        QemuBoard(tmp_path / "no-such.elf", tmp_path / "console.txt", start_timeout_s=10.0)
