"""A small campaign for the tests: 1.3 s flights (two 20 deg roll pulses), three samples x two
laws, with a payload and a motor lag drawn."""

from __future__ import annotations

from pathlib import Path

BASE_MISSION = """\
[mission]
name = "campaign-test"
duration_s = 1.3
seed = 1
link = "memory"

[[event]]
t_s = 0.5
action = "roll_pulses"
amplitude_deg = 20.0
width_s = 0.25
count = 2
gap_s = 0.2
alternate = true
"""

CAMPAIGN = """\
[campaign]
name = "test-campaign"
mission = "base.toml"
laws = ["paper", "px4"]
samples = 3
seed = 5
perturbation_t_s = 0.2

[parameters]
mass_kg = { dist = "uniform", min = 0.7, max = 0.9 }
motor_time_constant_s = { dist = "normal", mean = 0.05, std = 0.01, min = 0.03, max = 0.08 }
payload_mass_kg = { dist = "choice", values = [0.0, 0.08] }
payload_x_m = { dist = "uniform", min = -0.1, max = 0.1 }
"""


def write_campaign(folder: Path, text: str = CAMPAIGN, base: str = BASE_MISSION) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(base, encoding="utf-8")
    path = folder / "campaign.toml"
    path.write_text(text, encoding="utf-8")
    return path


def without_wall(rows: dict) -> dict:
    """The rows with the wall-clock column left out (the one column that differs per run)."""
    return {k: {c: v for c, v in r.items() if c != "wall_s"} for k, r in rows.items()}
