"""Peak resident memory as a process reports it about itself (hil_bridge.peak_rss)."""

from __future__ import annotations

import os
import subprocess
import sys

from hil_bridge.peak_rss import peak_rss_mb

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_the_peak_grows_by_what_the_process_touches():
    # GIVEN the peak so far  WHEN 64 MiB more are touched  THEN the peak is at least that higher
    before = peak_rss_mb()
    buf = bytearray(64 * 1024 * 1024 + int(before * 1024 * 1024))
    for i in range(0, len(buf), 4096):
        buf[i] = 1
    assert peak_rss_mb() >= before + 64.0
    del buf


def test_a_child_reports_its_own_peak_not_its_parents():
    # GIVEN a parent whose peak is above 200 MiB
    buf = bytearray(200 * 1024 * 1024)
    for i in range(0, len(buf), 4096):
        buf[i] = 1
    # WHEN it starts a small child that reports its own peak, and waits for it with wait4
    proc = subprocess.Popen(
        [sys.executable, "-c", "from hil_bridge.peak_rss import peak_rss_mb; print(peak_rss_mb())"],
        stdout=subprocess.PIPE,
        cwd=ROOT,
        text=True,
    )
    out = proc.stdout.read()
    _, _, usage = os.wait4(proc.pid, 0)
    proc.returncode = 0
    proc.stdout.close()
    del buf
    # THEN the child's own figure is small, while wait4's inherits the parent's peak on Linux
    own = float(out)
    assert 1.0 < own < 100.0
    if sys.platform.startswith("linux"):
        assert usage.ru_maxrss / 1024.0 > 190.0
