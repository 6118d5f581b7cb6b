"""The cycle budget of the firmware on the emulated Cortex-M4F, from the board's console.

The mps2-an386 board writes ``T <cycles hex>`` after every control tick (board_tick_begin ..
board_tick_end: decode, estimator, law, allocation, encode) and every 1000 ticks
``S <ticks> <worst> <stack bytes> <HIL RX drop> <HIL TX drop> <ground RX drop> <ground TX drop>``.
Cycles are of the board's 25 MHz SysTick clock (40 ns each). Under QEMU's ``-icount shift=N``
every instruction is 2^N ns of virtual time, so

    instructions = cycles * 40 / 2^N                                             (exact to 2^N/40)

The share of a 1 ms tick on a 200 MHz core (the F28377S's clock) assumes one instruction a
cycle (CPI = 1): single-cycle ALU and FPU adds and multiplies, as the Cortex-M4F and the C28x
FPU32 both issue; loads, branches and divides take more, so the share is a lower bound and
``share_cpi2_percent`` (CPI = 2) a pessimistic bound.
"""

from __future__ import annotations

import statistics
import subprocess
from dataclasses import asdict, dataclass
from pathlib import Path

SYSCLK_HZ = 25_000_000
TARGET_HZ = 200_000_000
TICK_S = 1e-3


@dataclass(frozen=True)
class TickBudget:
    """Instructions per control tick over one run of the image."""

    ticks: int
    worst_instructions: float
    median_instructions: float
    icount_shift: int
    share_cpi1_percent: float  # worst tick / (1 ms at 200 MHz), one instruction a cycle
    share_cpi2_percent: float
    stack_used_bytes: int  # painted-stack high-water mark (last S line), 0 if none yet
    rx_dropped_hil: int
    tx_dropped_hil: int
    rx_dropped_ground: int
    tx_dropped_ground: int

    def as_dict(self) -> dict:
        return asdict(self)


def cycles_to_instructions(cycles: float, icount_shift: int) -> float:
    """SysTick cycles (25 MHz) measured under ``-icount shift=N`` -> guest instructions."""
    return cycles * (1e9 / SYSCLK_HZ) / (1 << icount_shift)


def read_console(path: Path) -> tuple[list[int], list[list[int]]]:
    """(tick cycles, S-line fields) from a console file; a partial last line is ignored."""
    ticks: list[int] = []
    stats: list[list[int]] = []
    text = Path(path).read_bytes().decode("ascii", errors="replace")
    for line in text.split("\n")[:-1]:
        if line.startswith("T "):
            ticks.append(int(line[2:], 16))
        elif line.startswith("S "):
            stats.append([int(f) for f in line[2:].split()])
    return ticks, stats


def tick_budget(console_path: Path, icount_shift: int, skip_ticks: int = 0) -> TickBudget:
    """The budget of the ticks in ``console_path`` (after the first ``skip_ticks``)."""
    cycles, stats = read_console(console_path)
    cycles = cycles[skip_ticks:]
    if not cycles:
        raise ValueError(f"{console_path}: no tick lines (T ...): did the board fly?")
    worst = cycles_to_instructions(max(cycles), icount_shift)
    median = cycles_to_instructions(statistics.median(cycles), icount_shift)
    budget_instr = TARGET_HZ * TICK_S
    last = stats[-1] if stats else [0] * 7
    return TickBudget(
        ticks=len(cycles),
        worst_instructions=worst,
        median_instructions=median,
        icount_shift=icount_shift,
        share_cpi1_percent=100.0 * worst / budget_instr,
        share_cpi2_percent=200.0 * worst / budget_instr,
        stack_used_bytes=max((s[2] for s in stats), default=0),
        rx_dropped_hil=last[3],
        tx_dropped_hil=last[4],
        rx_dropped_ground=last[5],
        tx_dropped_ground=last[6],
    )


@dataclass(frozen=True)
class ImageSize:
    """``arm-none-eabi-size`` (Berkeley) of an image: flash = text + data (the initial values
    of .data are stored in flash), RAM = data + bss (bss includes the 8 KiB stack block)."""

    text: int
    data: int
    bss: int

    @property
    def flash_bytes(self) -> int:
        return self.text + self.data

    @property
    def ram_bytes(self) -> int:
        return self.data + self.bss


def image_size(elf: Path) -> ImageSize:
    out = subprocess.run(
        ["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    text, data, bss = (int(v) for v in out.splitlines()[1].split()[:3])
    return ImageSize(text=text, data=data, bss=bss)
