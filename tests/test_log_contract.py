"""The vehicle's view of a foreign plant writes the plant log's own format.

The controller may not import the plant (tests/test_layering.py), so ``controller.vehicle.process``
keeps its own copy of the column names; the runner reads either file as ``plant.csv``.
"""

from __future__ import annotations

from controller.vehicle.process import OBSERVED_PLANT_COLUMNS
from plant.physics.plant_log import PLANT_LOG_COLUMNS


def test_observed_plant_log_has_the_plant_log_columns() -> None:
    # GIVEN the plant's log columns and the vehicle's copy for plants that are not ours
    # THEN they are the same names in the same order
    assert OBSERVED_PLANT_COLUMNS == PLANT_LOG_COLUMNS
