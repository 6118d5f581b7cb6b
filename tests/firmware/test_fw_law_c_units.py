"""The C unit tests beside the law (firmware/law/tests: quaternion log near identity and π,
hysteresis, F(Θ) = 0, projection, allocation priorities, sequencer, mission items, parameters,
flight core, and the 64-pair convergence grid on the C baseline), built and run by the
firmware's Makefile; their output names every failed check."""

from __future__ import annotations

import subprocess

from missions.firmware_build import FIRMWARE, build


def test_c_unit_tests_of_the_law_pass(law_lib):
    # GIVEN the law built warning-free (-Werror)  WHEN its C tests run
    build("build/law_tests")
    proc = subprocess.run(
        [str(FIRMWARE / "build" / "law_tests")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    # THEN every check passes (the grid: 128 cases, both (·)⁺ variants)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 failed" in proc.stdout
