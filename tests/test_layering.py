"""The layering of DESIGN §3 and docs/architecture.md §1, checked on the source, by folder.

GIVEN every module of hil_bridge/, controller/ and plant/, each in a folder that names its layer
WHEN its imports are read (module level and inside functions)
THEN it imports only the project modules its folder may import (no lower package imports
``missions``; the controller never imports the plant; the bridge imports neither), and the
modules of a pure folder import no I/O, wall-clock or physics-engine module (the HIL link's
typed records, pure data, excepted).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("hil_bridge", "plant", "controller", "missions")

IO_MODULES = {
    "socket", "select", "selectors", "serial", "pymavlink", "mavsdk", "pybullet", "time",
    "threading", "multiprocessing", "subprocess", "asyncio", "hil_bridge", "matplotlib",
}
# Pure data shared by both ends of the HIL link: the one bridge module pure code may import.
RECORDS = "hil_bridge.records"


@dataclass(frozen=True)
class Layer:
    """What the modules of one folder (or one file) may import: project modules under
    ``imports`` (dotted prefixes); ``pure``: no module of IO_MODULES except ``io_allowed``."""

    imports: tuple[str, ...]
    pure: bool
    io_allowed: frozenset[str] = frozenset()


LAYERS: dict[str, Layer] = {
    "hil_bridge": Layer(("hil_bridge",), pure=False),
    "controller/law": Layer(("controller.law", RECORDS), pure=True),
    "controller/peers": Layer(("controller.law", "controller.peers"), pure=True),
    "controller/core": Layer(("controller.law", "controller.peers", "controller.core", RECORDS),
                             pure=True),
    "controller/vehicle": Layer(("controller", "hil_bridge"), pure=False),
    "controller/bench.py": Layer(("controller", "hil_bridge"), pure=False),
    "controller/__init__.py": Layer((), pure=True),
    "plant/model": Layer(("plant.model", RECORDS), pure=True),
    "plant/physics": Layer(("plant.model", "plant.physics", RECORDS), pure=True,
                           io_allowed=frozenset({"pybullet"})),
    "plant/process": Layer(("plant", "hil_bridge"), pure=False),
    "plant/bench.py": Layer(("plant", "hil_bridge"), pure=False),
    "plant/__init__.py": Layer((), pure=True),
}


def _layer_of(rel: str) -> str | None:
    """The most specific LAYERS key that ``rel`` (a posix path from the root) belongs to."""
    parts = rel.split("/")
    for n in range(len(parts), 0, -1):
        key = "/".join(parts[:n])
        if key in LAYERS:
            return key
    return None


def _imports(path: Path) -> set[str]:
    """Dotted names of every module ``path`` imports (``from a.b import c``: ``a.b``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.ImportFrom) and node.level:
            names.add("." * node.level + (node.module or ""))  # refused below: say it
    return names


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def layering_errors(rel: str, imports: set[str]) -> list[str]:
    """What is wrong with the imports of the module at ``rel``: one line per bad import."""
    key = _layer_of(rel)
    if key is None:
        return [f"{rel}: in no layer folder of tests/test_layering.py LAYERS: add its folder "
                "there (and to docs/architecture.md) with what it may import"]
    layer = LAYERS[key]
    errors = []
    for name in sorted(imports):
        if name.startswith("."):
            errors.append(f"{rel}: relative import {name!r}: spell the package out")
            continue
        top = name.split(".")[0]
        if top in PROJECT and not any(_under(name, p) for p in layer.imports):
            errors.append(f"{rel} imports {name}: {key} may import only "
                          f"{', '.join(layer.imports) or 'no project module'}")
        elif (layer.pure and top in IO_MODULES and top not in layer.io_allowed
              and not _under(name, RECORDS)):
            errors.append(f"{rel} imports {name}: {key} is pure (no I/O, clock or engine); "
                          "move that to process glue")
    return errors


def _modules() -> list[Path]:
    return [p for pkg in ("hil_bridge", "controller", "plant")
            for p in sorted((ROOT / pkg).rglob("*.py"))]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_module_imports_only_its_layers(path: Path) -> None:
    rel = path.relative_to(ROOT).as_posix()
    assert not layering_errors(rel, _imports(path)), "\n".join(layering_errors(rel, _imports(path)))


@pytest.mark.parametrize("rel, bad", [
    ("plant/process/simulator_link.py", "missions.verdict"),       # up into the application
    ("controller/vehicle/process.py", "missions.mission_file"),
    ("controller/law/mrac.py", "controller.core.flight_core"),     # law below the core
    ("controller/core/flight_core.py", "plant.model.params"),      # the controller's own copy
    ("controller/peers/px4.py", "time"),                           # a pure folder reads no clock
    ("hil_bridge/link.py", "controller.law.quat"),
])
def test_a_bad_import_is_refused(rel: str, bad: str) -> None:
    # GIVEN a module's real imports plus one import its folder may not have
    # WHEN the rule is applied THEN that import, and only it, is named
    good = _imports(ROOT / rel)
    errors = layering_errors(rel, good | {bad})
    assert len(errors) == 1 and bad in errors[0], errors


def test_every_folder_of_the_packages_has_a_layer() -> None:
    # GIVEN the folders with Python modules in controller/ and plant/ THEN each is a layer
    folders = {p.parent.relative_to(ROOT).as_posix() for pkg in ("controller", "plant")
               for p in (ROOT / pkg).rglob("*.py") if p.parent != ROOT / pkg}
    assert not folders - set(LAYERS), sorted(folders - set(LAYERS))
