"""Fixtures of the plant tests."""

from __future__ import annotations

import pytest

from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator


@pytest.fixture
def make_sim():
    """Simulator factory; every simulator it made is closed at the end of the test."""
    made: list[Simulator] = []

    def make(setup: PlantSetup | None = None, **kwargs) -> Simulator:
        sim = Simulator(setup if setup is not None else PlantSetup(**kwargs))
        made.append(sim)
        return sim

    try:
        yield make
    finally:
        for sim in made:
            sim.close()
