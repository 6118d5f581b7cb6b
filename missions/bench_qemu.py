"""``quadhil bench`` part ``firmware_qemu``: the firmware's budget on the emulated Cortex-M4F.

Flies flight test 1 (``--quick``: a 1 s mission with one pulse) with the firmware on QEMU's
mps2-an386 under ``-icount shift=5`` and reports the instructions of the whole control tick
(decode .. encode) worst and median over the flight, the worst tick as a share of 1 ms at
200 MHz (one instruction a cycle, ``missions.qemu_budget``), the image's text / data / bss,
the painted-stack high-water mark and the flight's real-time factor. Without the arm
toolchain or QEMU it says so in one line and reports nothing.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

SHORT_MISSION = """
[mission]
name = "pil-short"
duration_s = {duration_s}
seed = 3
mode = "lockstep"
link = "serial"
start = "hover"
start_height_m = 1.5

[controller]
adaptive = false

[[event]]
t_s = 0.3
action = "roll_pulses"
amplitude_deg = 10.0
width_s = 0.3
count = 1
gap_s = 0.5
alternate = false
"""


def short_mission(directory: Path, duration_s: float):
    """A short lockstep mission with one roll pulse at 0.3 s (``duration_s`` >= 0.7)."""
    from missions.mission_file import load_mission

    path = Path(directory) / "pil_short.toml"
    path.write_text(SHORT_MISSION.format(duration_s=duration_s), encoding="utf-8")
    return load_mission(path)


def run(quick: bool = False) -> dict[str, float]:
    from missions.mission_file import load_mission
    from missions.qemu_board import toolchain_missing
    from missions.qemu_vehicle import run_on_qemu
    from missions.runner import RunOptions

    why = toolchain_missing()
    if why:
        print(f"bench: firmware_qemu skipped: {why}", file=sys.stderr)
        return {}
    with tempfile.TemporaryDirectory(prefix="quadhil-bench-qemu-") as tmp:
        mission = short_mission(Path(tmp), 1.0) if quick else load_mission("flight-test-1")
        result = run_on_qemu(
            mission, RunOptions(out_dir=Path(tmp) / "out", gcs_url=None, plots=False)
        )
    fq = result.metrics["firmware_qemu"]
    b, img = fq["budget"], fq["image"]
    return {
        "pil_ticks": float(b["ticks"]),
        "pil_tick_worst_instructions": b["worst_instructions"],
        "pil_tick_median_instructions": b["median_instructions"],
        "pil_tick_worst_share_1ms_200mhz_cpi1_pct": b["share_cpi1_percent"],
        "pil_tick_worst_share_1ms_200mhz_cpi2_pct": b["share_cpi2_percent"],
        "pil_stack_used_bytes": float(b["stack_used_bytes"]),
        "pil_text_bytes": float(img["text"]),
        "pil_data_bytes": float(img["data"]),
        "pil_bss_bytes": float(img["bss"]),
        "pil_flash_bytes": float(img["flash_bytes"]),
        "pil_ram_bytes": float(img["ram_bytes"]),
        "pil_real_time_factor": float(result.metrics.get("real_time_factor") or 0.0),
    }
