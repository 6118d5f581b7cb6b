"""The layering of DESIGN §3, checked on the source: algorithm modules do no I/O.

GIVEN every module of controller/ and plant/ that is not process glue
WHEN its imports are read (module level and inside functions)
THEN none of them is an I/O, wall-clock or physics-engine module (the HIL link's typed records,
pure data, excepted), and the controller never imports the plant (its design values are its own
copy).
"""

from __future__ import annotations

import ast
import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

IO_MODULES = {
    "socket", "select", "selectors", "serial", "pymavlink", "mavsdk", "pybullet", "time",
    "threading", "multiprocessing", "subprocess", "asyncio", "hil_bridge", "matplotlib",
}
# Process glue: the only modules allowed to touch links, clocks or the engine.
GLUE = {
    "controller": ["cli.py", "bench*.py", "vehicle*.py", "ground_link*.py", "*_process.py"],
    "plant": ["cli.py", "bench*.py", "world*.py", "simulator*.py", "*_process.py"],
}


# Pure data shared by both ends of the HIL link: the one bridge module pure code may import.
PURE_ALLOWED = {"hil_bridge.records"}


def _imports(path: Path, *, allowed: set[str] = frozenset()) -> set[str]:
    """Top-level names of the modules ``path`` imports (modules in ``allowed`` left out)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names if a.name not in allowed)
        elif (isinstance(node, ast.ImportFrom) and node.module and node.level == 0
              and node.module not in allowed):
            names.add(node.module.split(".")[0])
    return names


def _pure_modules(package: str) -> list[Path]:
    out = []
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT / package).as_posix()
        if not any(fnmatch.fnmatch(rel, pat) for pat in GLUE[package]):
            out.append(path)
    return out


@pytest.mark.parametrize(
    "path",
    _pure_modules("controller") + _pure_modules("plant"),
    ids=lambda p: p.relative_to(ROOT).as_posix(),
)
def test_algorithm_module_does_no_io(path: Path) -> None:
    bad = _imports(path, allowed=PURE_ALLOWED) & IO_MODULES
    assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}: move that to process glue"


@pytest.mark.parametrize(
    "path", sorted((ROOT / "controller").rglob("*.py")), ids=lambda p: p.name
)
def test_controller_never_imports_the_plant(path: Path) -> None:
    assert "plant" not in _imports(path), f"controller/{path.name} imports plant"


@pytest.mark.parametrize("path", sorted((ROOT / "hil_bridge").rglob("*.py")), ids=lambda p: p.name)
def test_bridge_imports_neither_plant_nor_controller(path: Path) -> None:
    assert not _imports(path) & {"plant", "controller", "missions"}
