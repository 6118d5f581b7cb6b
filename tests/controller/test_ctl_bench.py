"""``quadhil bench`` part controller: it runs and reports its figures (no timing asserted)."""

from __future__ import annotations

import math

from controller import bench


def test_bench_reports_the_controller_step_and_its_references():
    # GIVEN the quick bench  WHEN run  THEN it reports finite, positive figures under the keys
    # missions/bench.py prints (speed itself is judged by reading them, not in a test)
    figures = bench.run(quick=True)
    for key in ("controller_step_us", "controller_step_p90_us", "controller_step_baseline_us",
                "controller_law_us", "controller_law_numpy_us"):
        assert key in figures and math.isfinite(figures[key]) and figures[key] > 0.0
    assert figures["controller_step_p90_us"] >= figures["controller_step_us"]
