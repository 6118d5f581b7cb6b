"""The hot path's record factories (``hil_bridge.records.record_factory``) build whole records.

A factory is ``tuple.__new__`` bound to a NamedTuple: it takes one tuple of all the fields
and does not check its length, so a call site that forgets or adds a field would build a
broken record silently.

GIVEN every module of the four packages
WHEN each call of a factory is read from the source
THEN it passes one tuple literal of exactly the record's fields (and ``tuple.__new__``
appears nowhere but in ``record_factory``); and each factory builds the record ``cls(*fields)``
would, field for field.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path
from types import MethodType

from hil_bridge import records

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hil_bridge", "plant", "controller", "missions")


def _modules() -> list[tuple[str, Path]]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            out.append((".".join(rel.parts).removesuffix(".__init__"), path))
    return out


def _factories(module: object) -> dict[str, type]:
    """Names in ``module`` bound to a factory -> the record class it builds."""
    return {
        name: value.__self__
        for name, value in vars(module).items()
        if isinstance(value, MethodType) and value.__func__ is tuple.__new__
    }


def test_every_factory_call_gives_exactly_the_record_fields():
    calls = 0
    for name, path in _modules():
        text = path.read_text()
        if "record_factory" not in text and "hil_bridge.records" not in text:
            continue  # no factory can be in scope
        tree = ast.parse(text, filename=str(path))
        factories = _factories(importlib.import_module(name))
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
                continue
            cls = factories.get(node.func.id)
            if cls is None:
                continue
            calls += 1
            where = f"{path.relative_to(ROOT)}:{node.lineno} {node.func.id}"
            assert len(node.args) == 1 and not node.keywords, f"{where}: one tuple argument"
            (arg,) = node.args
            assert isinstance(arg, ast.Tuple), f"{where}: a tuple literal of the fields"
            assert not any(isinstance(e, ast.Starred) for e in arg.elts), f"{where}: no *"
            assert len(arg.elts) == len(cls._fields), (
                f"{where}: {len(arg.elts)} values for {cls.__name__}{cls._fields}"
            )
    # the link codec (3), the simulator, the flight core, the trajectory generator, the
    # allocation and the PyBullet state conversion
    assert calls >= 8


def test_tuple_new_is_written_in_record_factory_only():
    for _, path in _modules():
        if path == ROOT / "hil_bridge" / "records.py":
            continue
        assert "tuple.__new__" not in path.read_text(), path.relative_to(ROOT)


def test_each_factory_builds_the_record_its_class_would():
    from controller.law import allocation, trajectory
    from plant.model import frames

    built = {
        records.new_sensor_frame: records.SensorFrame,
        records.new_actuator_frame: records.ActuatorFrame,
        records.new_ground_truth_frame: records.GroundTruthFrame,
        trajectory._new_command: trajectory.Command,
        allocation._new_allocation: allocation.AllocationResult,
        frames._new_body_state: frames.BodyState,
    }
    for factory, cls in built.items():
        values = tuple(range(10, 10 + len(cls._fields)))
        r = factory(values)
        assert type(r) is cls and r == cls(*values)
        assert r._asdict() == dict(zip(cls._fields, values, strict=True))
