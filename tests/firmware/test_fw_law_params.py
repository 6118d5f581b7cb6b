"""The firmware's parameter table cannot drift from controller/core/parameters.py: the generated
C files are what the generator writes now, and the library's table (names, kinds, defaults,
ranges as float32) is the Python table; set/get through the flight core checks ranges."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from controller.core import c_law
from controller.core.parameters import PARAM_SPECS
from controller.core.setup import VehicleSetup
from missions.firmware_build import FIRMWARE


def test_generated_table_is_up_to_date():
    # GIVEN controller/core/parameters.py  WHEN the generator renders the C table
    import importlib.util

    path = FIRMWARE / "tools" / "gen_params.py"
    spec = importlib.util.spec_from_file_location("gen_params", path)
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    h, c = gen.render()
    # THEN firmware/law/parameters.[ch] are exactly that (run firmware/tools/gen_params.py)
    assert (FIRMWARE / "law" / "parameters.h").read_text(encoding="utf-8") == h
    assert (FIRMWARE / "law" / "parameters.c").read_text(encoding="utf-8") == c


def test_library_table_is_the_python_table(law_lib):
    # GIVEN the table compiled into the library
    f32 = np.float32
    for i, s in enumerate(PARAM_SPECS):
        p = law_lib.param_spec_at(i).contents
        # THEN name, kind, default and range are the Python spec's (in float32), same index
        assert p.name.decode() == s.name
        assert p.kind == (1 if s.kind == "int" else 0)
        assert (p.default_value, p.min_value, p.max_value) == (
            f32(s.default),
            f32(s.min_value),
            f32(s.max_value),
        )
        assert p.unit.decode() == s.unit and p.description.decode("utf-8") == s.description
        assert law_lib.param_index(s.name.lower().encode()) == i
    assert not law_lib.param_spec_at(len(PARAM_SPECS))


def test_param_set_refuses_what_the_python_table_refuses(law_lib):
    core = c_law.CFlightCore(law_lib, VehicleSetup())
    i = [s.name for s in PARAM_SPECS].index("ATT_KQ")
    j = [s.name for s in PARAM_SPECS].index("ADAPTIVE")
    # GIVEN out-of-range, fractional-int and non-finite values  THEN each is refused
    for index, value in ((i, 20001.0), (i, -1.0), (j, 0.5), (i, float("nan"))):
        with pytest.raises(ValueError, match="refused"):
            core.set_param(index, value)
    # and an accepted value is stored and read back
    assert core.set_param(i, 150.0) == 150.0
    law_lib.fc_param_get.restype = ctypes.c_float
    assert law_lib.fc_param_get(core.core, i) == 150.0
