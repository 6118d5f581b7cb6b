"""The emulated-board tests need the arm toolchain and QEMU: without them, skip with one line."""

import pytest

from missions.qemu_board import toolchain_missing


def pytest_collection_modifyitems(config, items):
    why = toolchain_missing()
    if why is None:
        return
    skip = pytest.mark.skip(reason=why)
    for item in items:
        if "firmware_qemu" in str(item.fspath):
            item.add_marker(skip)
