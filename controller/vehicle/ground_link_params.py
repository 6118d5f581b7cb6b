"""The MAVLink parameter protocol over the flight core's ``ParamTable``.

PARAM_REQUEST_LIST streams every PARAM_VALUE (a few per ``service()`` call, so a list of
many parameters never stalls the 1 kHz loop); PARAM_REQUEST_READ answers by name
(``param_index == -1``) or by index; PARAM_SET range-checks through ``ParamSpec.check``:
accepted values are stored, ``vehicle.params_changed()`` is called and the new value is
echoed to every ground link; refused values are answered with the OLD value (so MAVSDK
and QGC see the set fail) and a STATUSTEXT that names the value and the allowed range.

Encoding follows PX4 (and MAVSDK, notes/mavsdk.md §3): floats travel as REAL32 (9); ints
as INT32 (6) **byte-wise**, the float whose bit pattern is the int32. Unknown names are not
answered (as PX4), only counted.
"""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import common as mav

from controller.law.param_table import ParamError, ParamSpec

REAL32 = mav.MAV_PARAM_TYPE_REAL32  # 9
INT32 = mav.MAV_PARAM_TYPE_INT32  # 6
# Integer types a PARAM_SET may declare for an int parameter: name, struct code, size.
_INT_TYPES: dict[int, str] = {
    mav.MAV_PARAM_TYPE_UINT8: "<B",
    mav.MAV_PARAM_TYPE_INT8: "<b",
    mav.MAV_PARAM_TYPE_UINT16: "<H",
    mav.MAV_PARAM_TYPE_INT16: "<h",
    mav.MAV_PARAM_TYPE_UINT32: "<I",
    mav.MAV_PARAM_TYPE_INT32: "<i",
}
_F32 = struct.Struct("<f")
_I32 = struct.Struct("<i")


def int_to_wire(value: int) -> float:
    """Byte-wise encoding: the float32 whose bits are the int32 ``value``."""
    return _F32.unpack(_I32.pack(value))[0]


def wire_to_int(raw: float, param_type: int = INT32) -> int:
    """Inverse of ``int_to_wire`` for any MAVLink integer type (its low bytes, little endian)."""
    code = _INT_TYPES[param_type]
    size = struct.calcsize(code)
    return struct.unpack(code, _F32.pack(raw)[:size])[0]


def encode(spec: ParamSpec, value: float | int) -> tuple[float, int]:
    """Stored value -> (param_value, param_type) of a PARAM_VALUE."""
    if spec.kind == "int":
        return int_to_wire(int(value)), INT32
    return float(value), REAL32


def decode(spec: ParamSpec, raw: float, param_type: int) -> float | int:
    """A PARAM_SET's (param_value, param_type) -> the number it means for ``spec``.

    Raises ParamError when the declared type does not fit the parameter's kind.
    """
    if spec.kind == "int":
        if param_type not in _INT_TYPES:
            raise ParamError(
                f"parameter {spec.name} is an integer (MAV_PARAM_TYPE_INT32), "
                f"got param_type {param_type}"
            )
        return wire_to_int(raw, param_type)
    if param_type != REAL32:
        raise ParamError(
            f"parameter {spec.name} is a float (MAV_PARAM_TYPE_REAL32), got param_type {param_type}"
        )
    return raw


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.split(b"\x00", 1)[0].decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]


class ParamProtocol:
    """Parameter requests of every ground link, answered from ``vehicle.params``.

    ``gl`` is the owning GroundLink: ``send_to(link, msg)``, ``broadcast(msg)``,
    ``warn(text)``, its counters and its vehicle.
    """

    def __init__(self, gl, per_service: int) -> None:
        self._gl = gl
        self._per_service = per_service
        self._queue: list[tuple[int, int]] = []  # (link, param index) still to send

    @property
    def pending(self) -> bool:
        return bool(self._queue)

    def _value_msg(self, index: int) -> mav.MAVLink_param_value_message:
        table = self._gl.vehicle.params
        spec = table.spec_at(index)
        raw, ptype = encode(spec, table.get(spec.name))
        return mav.MAVLink_param_value_message(
            spec.name.encode("ascii"), raw, ptype, len(table), index
        )

    def on_request_list(self, link: int, msg) -> None:
        # A new list request from this link replaces what is still queued for it.
        self._queue = [item for item in self._queue if item[0] != link]
        self._queue.extend((link, i) for i in range(len(self._gl.vehicle.params)))

    def on_request_read(self, link: int, msg) -> None:
        table = self._gl.vehicle.params
        c = self._gl.c
        if msg.param_index >= 0:
            if msg.param_index >= len(table):
                c.params_unknown += 1
                return
            index = msg.param_index
        else:
            name = _name(msg.param_id)
            if name not in table:
                c.params_unknown += 1
                return
            index = table.index(name)
        self._gl.send_to(link, self._value_msg(index))
        c.params_sent += 1

    def on_set(self, link: int, msg) -> None:
        gl = self._gl
        table = gl.vehicle.params
        name = _name(msg.param_id)
        if name not in table:
            gl.c.params_unknown += 1
            gl.warn(f"PARAM_SET {name!r}: no such parameter", cause="param unknown")
            return
        index = table.index(name)
        spec = table.spec_at(index)
        try:
            value = decode(spec, msg.param_value, msg.param_type)
            if isinstance(value, float) and math.isnan(value):
                raise ParamError(f"parameter {spec.name}: NaN is not a finite number")
            version = table.version
            table.set(spec.name, value)
        except ParamError as exc:
            gl.c.params_rejected += 1
            gl.warn(f"PARAM_SET refused: {exc}", cause="param refused")
            gl.send_to(link, self._value_msg(index))  # the old value: the set did not happen
            gl.c.params_sent += 1
            return
        gl.c.params_set += 1
        if table.version != version:
            gl.vehicle.params_changed()
        gl.broadcast(self._value_msg(index))
        gl.c.params_sent += 1

    def pump(self) -> None:
        """Send up to ``per_service`` queued PARAM_VALUEs of a list request."""
        n = min(self._per_service, len(self._queue))
        batch, self._queue = self._queue[:n], self._queue[n:]
        for link, index in batch:
            self._gl.send_to(link, self._value_msg(index))
        self._gl.c.params_sent += n
