"""ArduPilot SITL process handling (``missions.ardupilot_sitl``) without a build: instance
claims that never collide, a missing build named, a stale working folder refused."""

from __future__ import annotations

import os

import pytest

from missions.ardupilot_sitl import (
    ArduPilotBuild,
    ArduPilotSitl,
    SitlError,
    claim_instance,
    find_build,
)


def test_two_claims_get_two_instances():
    # GIVEN one run holding an instance WHEN a second run claims one
    n1, fd1 = claim_instance()
    try:
        n2, fd2 = claim_instance()
        os.close(fd2)
    finally:
        os.close(fd1)
    # THEN it gets another (the lock is held for the first run's lifetime)
    assert n1 != n2


def test_missing_build_is_named(tmp_path):
    with pytest.raises(SitlError, match="bin/arducopter"):
        find_build(tmp_path)


def test_no_build_given(monkeypatch):
    monkeypatch.delenv("ARDUPILOT_SITL_BUILD", raising=False)
    with pytest.raises(SitlError, match="ARDUPILOT_SITL_BUILD"):
        find_build(None)


def test_old_working_folder_refused(tmp_path):
    # GIVEN a working folder with a previous run's eeprom.bin
    (tmp_path / "eeprom.bin").write_bytes(b"\0")
    sitl = ArduPilotSitl(ArduPilotBuild(tmp_path, tmp_path / "x", tmp_path / "y"), tmp_path)
    # THEN SITL is not started there (the old parameters would come back)
    with pytest.raises(SitlError, match="must be new"):
        sitl.start()
    assert sitl.popen is None and sitl.stop() is None
