"""Fixtures of the ground-link tests (rig: ``ground_rig``; fake core: ``ground_fakes``)."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from ground_rig import Rig, make_rig


@pytest.fixture
def rig() -> Iterator[Rig]:
    r, close = make_rig()
    try:
        yield r
    finally:
        close()


@pytest.fixture
def rig_factory() -> Iterator[Callable[..., Rig]]:
    closers = []

    def factory(**kwargs) -> Rig:
        r, close = make_rig(**kwargs)
        closers.append(close)
        return r

    try:
        yield factory
    finally:
        for close in closers:
            close()
