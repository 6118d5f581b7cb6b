"""Serial link budget: will the HIL traffic fit the UART at this baud rate?

A UART byte costs ``bits_per_byte`` = 10 bits on the wire (8N1: start, 8 data, stop). The
link is full duplex, so each direction is budgeted on its own:

* down (simulator -> board): HIL_SENSOR at the sensor rate, HIL_GPS and HIL_STATE_QUATERNION
  at theirs;
* up (board -> simulator): one HIL_ACTUATOR_CONTROLS per HIL_SENSOR (lockstep), plus the
  autopilot's HEARTBEAT.

Frame sizes are the worst case (12 bytes of header and checksum, the full payload, 13 more
when signed): a payload is only shorter when it ends in zeros, and an armed actuator frame
never does (its last byte is ``mode`` with bit 128 set), so an armed HIL_ACTUATOR_CONTROLS
is always 93 bytes. A configuration whose busier direction exceeds ``limit`` (90 %) is
refused with ``SerialBudgetError`` naming the highest sensor rate that fits; with
``allow_over=True`` it is a warning instead.

Note: a USB CDC-ACM port (``/dev/ttyACM*``, PX4 boards on USB) ignores its nominal baud and
is limited by USB instead; its budget is not this one (use ``allow_over``).

Pure module: no I/O (the warning goes through ``warnings``).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

from hil_bridge.payloads import (
    MSG_ID_HIL_ACTUATOR_CONTROLS,
    MSG_ID_HIL_GPS,
    MSG_ID_HIL_SENSOR,
    MSG_ID_HIL_STATE_QUATERNION,
)
from hil_bridge.wire import PAYLOAD_LEN, SIGNATURE_LEN

FRAME_OVERHEAD_BYTES = 12  # 10-byte MAVLink 2 header + 2-byte checksum
MSG_ID_HEARTBEAT = 0
STANDARD_RATES_HZ = (1000, 800, 500, 400, 250, 200, 100, 50)


class SerialBudgetError(ValueError):
    """The configured HIL traffic does not fit the serial link."""


def frame_bytes(msgid: int, *, signed: bool = False) -> int:
    """Largest MAVLink 2 frame of a message id [bytes]."""
    return FRAME_OVERHEAD_BYTES + PAYLOAD_LEN[msgid] + (SIGNATURE_LEN if signed else 0)


@dataclasses.dataclass(frozen=True)
class BudgetLine:
    message: str
    direction: str  # "down" (to the board) or "up" (from the board)
    rate_hz: float
    frame_bytes: int

    def bits_per_s(self, bits_per_byte: int) -> float:
        return self.rate_hz * self.frame_bytes * bits_per_byte


@dataclasses.dataclass(frozen=True)
class SerialBudget:
    """The budget of one configuration (see ``serial_budget``)."""

    baud: int
    bits_per_byte: int
    limit: float
    lines: tuple[BudgetLine, ...]
    down_bits_per_s: float
    up_bits_per_s: float
    max_sensor_rate_hz: float  # highest sensor rate (integer Hz) with both directions <= limit

    @property
    def down_utilization(self) -> float:
        return self.down_bits_per_s / self.baud

    @property
    def up_utilization(self) -> float:
        return self.up_bits_per_s / self.baud

    @property
    def utilization(self) -> float:
        """The busier direction's share of the baud rate."""
        return max(self.down_utilization, self.up_utilization)

    @property
    def fits(self) -> bool:
        return self.utilization <= self.limit

    @property
    def highest_standard_rate_hz(self) -> int | None:
        return next((r for r in STANDARD_RATES_HZ if r <= self.max_sensor_rate_hz), None)

    def format(self) -> str:
        """The budget as a few lines: each stream, both directions, the verdict."""
        out = [f"serial budget at {self.baud} baud ({self.bits_per_byte} bits/byte):"]
        for ln in self.lines:
            out.append(
                f"  {ln.direction:4s} {ln.message:22s} {ln.rate_hz:8.1f} Hz x {ln.frame_bytes:3d} B"
                f" = {ln.bits_per_s(self.bits_per_byte) / 1000:8.1f} kbit/s"
            )
        out.append(
            f"  down {self.down_utilization:6.1%}, up {self.up_utilization:6.1%} "
            f"(limit {self.limit:.0%}): " + ("fits" if self.fits else "DOES NOT FIT")
        )
        std = self.highest_standard_rate_hz
        out.append(
            f"  highest sensor rate that fits: {self.max_sensor_rate_hz:.0f} Hz"
            + (f" (standard rate: {std} Hz)" if std else "")
        )
        return "\n".join(out)


def serial_budget(
    baud: int,
    sensor_rate_hz: float,
    *,
    gps_rate_hz: float = 0.0,
    truth_rate_hz: float = 0.0,
    heartbeat_rate_hz: float = 1.0,
    signed: bool = False,
    limit: float = 0.9,
    bits_per_byte: int = 10,
) -> SerialBudget:
    """Budget of HIL traffic at ``baud`` (rates in Hz; one actuator frame per sensor frame)."""
    if not isinstance(baud, int) or baud <= 0:
        raise ValueError(f"baud must be a positive integer, got {baud!r}")
    for name, v in (
        ("sensor_rate_hz", sensor_rate_hz),
        ("gps_rate_hz", gps_rate_hz),
        ("truth_rate_hz", truth_rate_hz),
        ("heartbeat_rate_hz", heartbeat_rate_hz),
    ):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite rate >= 0 Hz, got {v!r}")
    if not 0 < limit <= 1:
        raise ValueError(f"limit must be in (0, 1], got {limit}")
    sensor_b = frame_bytes(MSG_ID_HIL_SENSOR, signed=signed)
    act_b = frame_bytes(MSG_ID_HIL_ACTUATOR_CONTROLS, signed=signed)
    lines = [BudgetLine("HIL_SENSOR", "down", float(sensor_rate_hz), sensor_b)]
    if gps_rate_hz:
        lines.append(
            BudgetLine("HIL_GPS", "down", gps_rate_hz, frame_bytes(MSG_ID_HIL_GPS, signed=signed))
        )
    if truth_rate_hz:
        lines.append(
            BudgetLine("HIL_STATE_QUATERNION", "down", truth_rate_hz,
                       frame_bytes(MSG_ID_HIL_STATE_QUATERNION, signed=signed))
        )  # fmt: skip
    lines.append(BudgetLine("HIL_ACTUATOR_CONTROLS", "up", float(sensor_rate_hz), act_b))
    if heartbeat_rate_hz:
        lines.append(
            BudgetLine(
                "HEARTBEAT", "up", heartbeat_rate_hz, frame_bytes(MSG_ID_HEARTBEAT, signed=signed)
            )
        )
    down = sum(ln.bits_per_s(bits_per_byte) for ln in lines if ln.direction == "down")
    up = sum(ln.bits_per_s(bits_per_byte) for ln in lines if ln.direction == "up")
    # highest sensor rate with both directions within the limit (the other streams fixed)
    cap = limit * baud
    down_fixed = down - sensor_rate_hz * sensor_b * bits_per_byte
    up_fixed = up - sensor_rate_hz * act_b * bits_per_byte
    r_down = (cap - down_fixed) / (sensor_b * bits_per_byte)
    r_up = (cap - up_fixed) / (act_b * bits_per_byte)
    max_rate = max(0.0, math.floor(min(r_down, r_up)))
    return SerialBudget(
        baud=baud,
        bits_per_byte=bits_per_byte,
        limit=limit,
        lines=tuple(lines),
        down_bits_per_s=down,
        up_bits_per_s=up,
        max_sensor_rate_hz=float(max_rate),
    )


def check_serial_budget(
    baud: int, sensor_rate_hz: float, *, allow_over: bool = False, **kw
) -> SerialBudget:
    """``serial_budget``, refused (``SerialBudgetError``) when it does not fit, unless
    ``allow_over``, which turns the refusal into a ``RuntimeWarning``."""
    b = serial_budget(baud, sensor_rate_hz, **kw)
    if not b.fits:
        std = b.highest_standard_rate_hz
        msg = (
            f"HIL at {sensor_rate_hz:g} Hz needs {b.utilization:.1%} of {baud} baud "
            f"(limit {b.limit:.0%}); the highest sensor rate that fits is "
            f"{b.max_sensor_rate_hz:.0f} Hz"
            + (f" (standard: {std} Hz)" if std else "")
            + f"; at {sensor_rate_hz:g} Hz it needs at least "
            f"{math.ceil(max(b.down_bits_per_s, b.up_bits_per_s) / b.limit)} baud"
        )
        if not allow_over:
            raise SerialBudgetError(msg + "\n" + b.format())
        warnings.warn(msg + " (allowed by override)", RuntimeWarning, stacklevel=2)
    return b
