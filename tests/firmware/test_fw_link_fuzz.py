"""The link fuzz: 100,000 frames of garbage, truncated frames, wrong checksums and foreign
system ids mixed with valid traffic on both links of the whole firmware (app and law), built
with -fsanitize=address,undefined (any finding aborts). The fuzzer (firmware/app/tests/
fuzz_links.c) checks the firmware's own counters against what it sent: every valid frame
taken, every foreign one counted and dropped, every new sensor frame flown and answered once,
repeated ones answered again, older ones not at all."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from missions.firmware_build import FIRMWARE, build, c_compiler

FRAMES = 100_000


def test_the_firmware_survives_and_counts_100000_fuzzed_frames_under_asan_and_ubsan():
    if c_compiler() is None:
        pytest.skip("no C compiler ($CC or cc): the firmware cannot be built")
    build("fuzz-asan")
    # GIVEN the sanitizer build WHEN it takes 100,000 fuzzed frames on its two links
    proc = subprocess.run(
        [str(FIRMWARE / "build" / "asan" / "fw_fuzz"), str(FRAMES)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"},
    )
    # THEN it neither crashed nor tripped a sanitizer, and every count is what was sent
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr
    out = json.loads(proc.stdout)
    assert out["frames"] == FRAMES and out["failed_checks"] == 0
    for link in ("hil_sent", "ground_sent"):
        valid, garbage, truncated, bad_crc, foreign = out[link]
        assert min(valid, garbage, truncated, bad_crc, foreign) > 1000  # every kind, often
    assert out["hil_crc_errors"] > 0 and out["ground_crc_errors"] > 0
    assert out["ticks"] == out["sensor_new"] > 1000  # the law flew the fuzzed sensor stream
    assert out["bad_sensor_frames"] > 0  # NaN / inf sensor values reached it and were counted
