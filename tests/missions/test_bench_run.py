"""The bench's in-run references and the ratios every µs figure gets (not their speed)."""

from __future__ import annotations

import math

from missions import bench_run


def test_the_references_are_measured_and_divide_every_microsecond_figure():
    # GIVEN the two references measured now, and figures of several kinds
    refs = bench_run.references(quick=True)
    assert all(math.isfinite(v) and v > 0 for v in refs.values())
    figures = {"plant_tick_us": 30.0, "sitl_udp_rtf": 5.0, **refs}
    # WHEN the ratios are taken  THEN each *_us figure (not the references, not the rest)
    # comes back divided by each reference
    ratios = bench_run.per_reference(figures, refs)
    assert ratios == {
        "plant_tick_us_per_pymavlink": 30.0 / refs["ref_pymavlink_us"],
        "plant_tick_us_per_pyloop": 30.0 / refs["ref_python_loop_us"],
    }


def test_the_python_reference_loop_keeps_a_unit_quaternion():
    # GIVEN the reference loop's 1,000 normalised integration steps  THEN |q| stays 1, so the
    # loop did its arithmetic (w of a rotation of 0.37 rad/s over 1 s: cos(0.187))
    w = bench_run._python_loop()
    assert abs(w - math.cos(0.5 * math.sqrt(0.3**2 + 0.2**2 + 0.1**2))) < 1e-9
