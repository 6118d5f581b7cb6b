"""``quadhil run --signing-key``: the plant and the vehicle it starts sign the HIL link; and
metrics.json holds both ends' link counters."""

from __future__ import annotations

import json
from pathlib import Path

MISSION = """
[mission]
name = "signed"
duration_s = 1.0
seed = 2
link = "{link}"
"""


def _tlog_frames(path: Path) -> list[bytes]:
    """The MAVLink 2 frames of a tlog (8-byte time stamp, then the frame)."""
    data, i, frames = path.read_bytes(), 0, []
    while i + 8 + 12 <= len(data):
        j = i + 8
        assert data[j] == 0xFD, f"not a MAVLink 2 frame at byte {j}"
        n = 12 + data[j + 1] + (13 if data[j + 2] & 1 else 0)
        frames.append(data[j : j + n])
        i = j + n
    return frames


def test_quadhil_run_with_a_signing_key_flies_a_signed_hil_link(tmp_path):
    # GIVEN a key file, `quadhil run --signing-key FILE` and a mission over UDP
    import argparse

    from missions import run_cli
    from missions.mission_file import parse_mission
    from missions.runner import RunOptions, run_mission

    key = tmp_path / "hil.key"
    key.write_text("5a" * 32 + "\n")
    parser = argparse.ArgumentParser()
    run_cli.add_arguments(parser)
    args = parser.parse_args(["signed.toml", "--out", "x", "--signing-key", str(key)])
    # WHEN flown with that key (no plots: they are not the subject)
    result = run_mission(parse_mission(MISSION.format(link="udp"), source="signed.toml"),
                         RunOptions(out_dir=tmp_path / "out", progress=None, gcs_url=None,
                                    plots=False, signing_key=args.signing_key))
    # THEN it is ok, every frame of the HIL link in flight.tlog is signed, and neither end
    # refused a frame (both have the key); metrics.json holds both ends' counters
    assert result.ok, result.verdict
    frames = _tlog_frames(tmp_path / "out" / "flight.tlog")
    assert len(frames) > 1000 and all(f[2] & 1 for f in frames)
    counters = json.loads((tmp_path / "out" / "metrics.json").read_text())["link_counters"]
    for end in ("plant", "vehicle"):
        assert counters[end]["signature_rejects"] == 0 and counters[end]["frames_in"] > 1000
    assert counters["vehicle"]["sensors_answered"] >= result.metrics["ticks"]


def test_a_signing_key_that_is_no_key_is_refused_before_anything_flies(tmp_path):
    import pytest

    from missions.mission_file import parse_mission
    from missions.runner import RunError, RunOptions, run_mission

    with pytest.raises(RunError, match="--signing-key: signing key 'abc'"):
        run_mission(parse_mission(MISSION.format(link="udp"), source="signed.toml"),
                    RunOptions(out_dir=tmp_path / "out", progress=None, signing_key="abc"))


def test_an_in_memory_run_reports_the_vehicle_ends_counters_too(tmp_path):
    # GIVEN the in-memory link WHEN flown THEN metrics.json has the vehicle end's counters
    # beside the plant's: it answered every tick the plant sent, and both saw no garbage
    from missions.mission_file import parse_mission
    from missions.runner import RunOptions, run_mission

    result = run_mission(parse_mission(MISSION.format(link="memory"), source="m.toml"),
                         RunOptions(out_dir=tmp_path / "mem", progress=None, plots=False))
    counters = json.loads((tmp_path / "mem" / "metrics.json").read_text())["link_counters"]
    plant, vehicle = counters["plant"], counters["vehicle"]
    assert vehicle["sensors_answered"] == plant["replies"] == result.metrics["ticks"]
    assert vehicle["frames_out"] == plant["frames_in"] and plant["parse_errors"] == 0
