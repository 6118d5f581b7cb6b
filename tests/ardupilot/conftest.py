"""The ArduPilot tests fly the real ArduCopter SITL named by ``ARDUPILOT_SITL_BUILD``
(``.ci/run`` sets it to ../shared/ardupilot-sitl when that folder exists)."""

from __future__ import annotations

import os

import pytest

from missions.ardupilot_sitl import ENV_BUILD, SitlError, find_build


@pytest.fixture(scope="session")
def ardupilot_build():
    """The build, or a one-line skip saying why there is none."""
    if not os.environ.get(ENV_BUILD):
        pytest.skip(f"{ENV_BUILD} not set: no ArduCopter SITL build to fly")
    try:
        return find_build()
    except SitlError as exc:
        pytest.skip(str(exc).splitlines()[0])
