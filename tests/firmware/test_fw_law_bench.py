"""``quadhil bench`` part firmware: it runs and reports the C step beside the Python step
(no timing asserted: speed is read from the figures, not tested)."""

from __future__ import annotations

import math

from missions import bench_firmware


def test_bench_reports_the_c_step_beside_the_python_step(law_lib):
    # GIVEN the quick bench  WHEN run  THEN finite, positive figures under the printed keys
    figures = bench_firmware.run(quick=True)
    for key in ("firmware_c_step_us", "firmware_c_step_baseline_us", "firmware_c_step_ctypes_us",
                "firmware_py_step_us", "firmware_py_over_c"):
        assert key in figures and math.isfinite(figures[key]) and figures[key] > 0.0
    assert figures["firmware_py_over_c"] == (
        figures["firmware_py_step_us"] / figures["firmware_c_step_us"])
