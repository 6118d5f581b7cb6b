"""The C law's host shared library for the firmware tests: built once per session with the
firmware's Makefile; every test here skips, saying why, when there is no C compiler."""

from __future__ import annotations

import fw_law
import pytest

from controller.core import c_law
from missions.firmware_build import build_law, c_compiler


@pytest.fixture(scope="session")
def law_lib():
    if c_compiler() is None:
        pytest.skip("no C compiler ($CC or cc): the C law cannot be built")
    lib = c_law.load(build_law())
    return fw_law.declare(lib)
