"""telemetry.csv: every column in the dictionary with a unit, the estimate's Euler angles."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from controller.core.vehicle_log import VEHICLE_LOG_COLUMNS
from controller.law import quat
from hil_bridge.ticklog import TickLog, read_ticklog
from missions.telemetry import TELEMETRY_COLUMNS, merge_logs
from missions.telemetry_columns import COLUMNS, markdown
from plant.physics.plant_log import PLANT_LOG_COLUMNS

ROOT = Path(__file__).resolve().parents[2]


def test_every_column_has_a_unit_and_a_meaning_and_nothing_else_is_listed():
    assert set(COLUMNS) == set(TELEMETRY_COLUMNS)
    for name in TELEMETRY_COLUMNS:
        unit, meaning = COLUMNS[name]
        assert unit and len(meaning) > 8, name


def test_docs_columns_md_is_the_dictionary():
    assert (ROOT / "docs" / "columns.md").read_text() == markdown(), (
        "docs/columns.md is stale: python -m missions.telemetry_columns > docs/columns.md")


def test_the_estimates_euler_angles_are_derived_from_its_quaternion(tmp_path):
    # GIVEN logs whose estimate is roll 5°, pitch -3°, yaw 40°
    q_est = quat.from_euler_zyx(math.radians(5.0), math.radians(-3.0), math.radians(40.0))
    plant = TickLog(tmp_path / "plant.csv", PLANT_LOG_COLUMNS)
    vehicle = TickLog(tmp_path / "vehicle.csv", VEHICLE_LOG_COLUMNS)
    for k in range(3):
        p = dict.fromkeys(PLANT_LOG_COLUMNS, 0.0)
        p.update(t_us=(k + 1) * 1000, true_qw=1.0)
        plant.append(tuple(p[c] for c in PLANT_LOG_COLUMNS))
        v = dict.fromkeys(VEHICLE_LOG_COLUMNS, 0.0)
        v.update(t_us=(k + 1) * 1000, mission_t_us=k * 1000, cmd_qw=1.0, ref_qw=1.0)
        v.update(zip(("est_qw", "est_qx", "est_qy", "est_qz"), q_est))
        vehicle.append(tuple(v[c] for c in VEHICLE_LOG_COLUMNS))
    plant.close()
    vehicle.close()
    # WHEN joined into telemetry.csv
    merge_logs(tmp_path / "plant.csv", tmp_path / "vehicle.csv", tmp_path / "t.csv")
    columns, data = read_ticklog(tmp_path / "t.csv")
    col = {c: data[:, i] for i, c in enumerate(columns)}
    # THEN est_roll/pitch/yaw_deg carry those angles
    assert col["est_roll_deg"] == pytest.approx([5.0] * 3, abs=1e-9)
    assert col["est_pitch_deg"] == pytest.approx([-3.0] * 3, abs=1e-9)
    assert col["est_yaw_deg"] == pytest.approx([40.0] * 3, abs=1e-9)


def test_demo_help_cites_only_documents_in_this_repository():
    # GIVEN quadhil demo --help
    import argparse
    import re

    from missions import demo

    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    text = parser.format_help()
    # THEN no DESIGN section (DESIGN.md is not in this repository) and every file it names exists
    assert "DESIGN" not in text
    for name in re.findall(r"[\w/]+\.md", text):
        assert (ROOT / name).exists(), name
