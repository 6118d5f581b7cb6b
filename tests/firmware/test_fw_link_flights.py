"""Software in the loop: the paper's flight tests 1 and 2 with the C firmware as the vehicle.

`quadhil run MISSION --vehicle-program firmware --link serial`: the plant process flies
``quadhil-fw`` over a pseudo-terminal pair at 2 Mbaud, the real MAVSDK sets the mission's
parameters, uploads its controller events and arms it over the firmware's ground link (UDP).
The figures must be the Python vehicle's (the same mission in memory: a lockstep flight is
bit for bit the same over any link) within the issue's bounds: 1 percentage point of
overshoot, 5 ms of rise time, 0.3 deg of tracking error, 0.05 s of settling. The two laws
differ only by float32 against float64 arithmetic; the closed loop keeps that difference small.
"""

from __future__ import annotations

import pytest

from missions import fw_vehicle
from missions.firmware_build import c_compiler
from missions.mission_file import load_mission
from missions.runner import RunOptions, run_mission

pytestmark = pytest.mark.slow

OVERSHOOT_PP = 1.0
RISE_S = 0.005
ERROR_DEG = 0.3
SETTLE_S = 0.05


@pytest.fixture(scope="module")
def firmware():
    if c_compiler() is None:
        pytest.skip("no C compiler ($CC or cc): the firmware cannot be built")
    return fw_vehicle.build_host()


def _differences(py: dict, fw: dict) -> dict[str, float]:
    """The largest difference of each kind of figure between two runs' metrics."""
    assert len(py["steps"]) == len(fw["steps"]) > 0
    diff = {"overshoot_pp": 0.0, "rise_s": 0.0, "error_deg": 0.0, "settle_s": 0.0}

    def more(kind: str, a: float, b: float) -> None:
        diff[kind] = max(diff[kind], abs(a - b))

    for a, b in zip(py["steps"], fw["steps"]):
        more("overshoot_pp", a["overshoot_pct"], b["overshoot_pct"])
        more("rise_s", a["rise_time_s"], b["rise_time_s"])
    errors = ("rms_vs_cmd_deg", "max_vs_cmd_deg", "rms_vs_ref_deg", "max_vs_ref_deg")
    segments = [py["tracking"]["all"], *py["tracking"]["segments"]]
    fw_segments = [fw["tracking"]["all"], *fw["tracking"]["segments"]]
    for a, b in zip(segments, fw_segments, strict=True):
        for k in errors:
            more("error_deg", a[k], b[k])
    for a, b in zip(py["pulses"], fw["pulses"], strict=True):
        more("error_deg", a["rms_vs_cmd_deg"], b["rms_vs_cmd_deg"])
        more("error_deg", a["max_vs_cmd_deg"], b["max_vs_cmd_deg"])
    for a, b in zip(py["payload_events"], fw["payload_events"], strict=True):
        more("error_deg", a["tilt_deg"], b["tilt_deg"])
    for a, b in zip(py["adaptation_events"], fw["adaptation_events"], strict=True):
        more("settle_s", a["time_to_tilt_below_1deg_s"], b["time_to_tilt_below_1deg_s"])
        more("error_deg", a["steady_tilt_mean_deg"], b["steady_tilt_mean_deg"])
    return diff


@pytest.mark.parametrize("name", ["flight-test-1", "flight-test-2"])
def test_the_firmware_flies_the_flight_test_as_the_python_vehicle(name, firmware, tmp_path):
    mission = load_mission(name)
    # GIVEN the flight test flown by the firmware over a serial pty, driven through MAVSDK
    fw_run = run_mission(
        mission,
        RunOptions(
            out_dir=tmp_path / "fw",
            link="serial",
            vehicle_program="firmware",
            gcs_url=None,
            progress=None,
            plots=False,
        ),
    )
    # AND by the Python vehicle
    py_run = run_mission(
        mission, RunOptions(out_dir=tmp_path / "py", link="memory", progress=None, plots=False)
    )
    fw, py = fw_run.metrics, py_run.metrics
    c = fw["link_counters"]["firmware"]
    # THEN both flights are judged ok (the runner's verdict)
    assert fw_run.ok and py_run.ok, (fw["verdict"], py["verdict"], c)
    # AND MAVSDK set every parameter, uploaded every event and armed it over the ground link
    assert c["params_set"] == len(mission.controller)
    assert c["params_rejected"] == c["params_unknown"] == 0
    assert c["mission_items_in"] == len(mission.controller_events)
    assert c["mission_uploads"] == 1 and c["mission_rejected"] == 0
    assert c["commands"] >= 2 and c["commands_refused"] == 0  # arm, start mission
    # AND it answered every sensor frame of the flight once, with no bad input on a clean line
    assert fw["ticks"] == py["ticks"] == round(mission.duration_s * mission.rate_hz), c
    assert c["sensor_frames"] == fw["plant_ticks"] + fw["boot_ticks"]
    for link in ("hil", "ground"):
        assert c[link]["crc_errors"] == c[link]["parse_errors"] == c[link]["foreign_system"] == 0
    # AND its figures are the Python vehicle's within the bounds
    d = _differences(py, fw)
    assert d["overshoot_pp"] <= OVERSHOOT_PP, d
    assert d["rise_s"] <= RISE_S, d
    assert d["error_deg"] <= ERROR_DEG, d
    assert d["settle_s"] <= SETTLE_S, d
