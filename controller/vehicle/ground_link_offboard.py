"""Offboard control: SET_ATTITUDE_TARGET -> ``OffboardSetpoint``; set-point loss -> HOLD.

Two forms are accepted (``type_mask`` bit 0x80, ATTITUDE_IGNORE, tells them apart, as
MAVSDK sends them, notes/mavsdk.md §3):

* attitude: ``q`` (w, x, y, z, body -> NED, normalized here if within 1e-3 of unit norm) and
  ``thrust``; body-rate fields are not used (MAVSDK sends type_mask 7, rates ignored);
* body rates: ``type_mask`` with 0x80 and none of the rate-ignore bits 0x07, rates in rad/s
  in body FRD, and ``thrust``.

``thrust`` must be given (bit 0x40 THROTTLE_IGNORE clear, no THRUST_BODY_SET 0x20) and lie in
[0, 1]. Anything else is refused, counted, and reported by STATUSTEXT at most once a second.
Set points are passed on in any mode (PX4 also wants the stream before OFFBOARD is entered).
In OFFBOARD, when no set point arrived for ``timeout_s``, the vehicle is switched to HOLD
and told why; the ground link has no other failsafe (the vehicle keeps flying its mission
when the ground stations go away).
"""

from __future__ import annotations

import math

from controller.core.vehicle_api import OffboardSetpoint

IGNORE_RATES = 0b111
THRUST_BODY_SET = 0x20
THROTTLE_IGNORE = 0x40
ATTITUDE_IGNORE = 0x80
NORM_TOLERANCE = 1e-3


def decode_setpoint(msg, t_us: int) -> OffboardSetpoint:
    """A SET_ATTITUDE_TARGET -> OffboardSetpoint; ValueError saying what is unsupported."""
    mask = msg.type_mask
    if mask & (THROTTLE_IGNORE | THRUST_BODY_SET):
        raise ValueError(
            f"type_mask 0x{mask:02x}: a collective thrust is required (no 0x40/0x20 bits)"
        )
    thrust = msg.thrust
    if not 0.0 <= thrust <= 1.0:  # NaN fails too
        raise ValueError(f"thrust {thrust} outside [0, 1]")
    if mask & ATTITUDE_IGNORE:
        if mask & IGNORE_RATES:
            raise ValueError(
                f"type_mask 0x{mask:02x}: body-rate set points need all three rates"
            )
        rates = (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
        if not all(math.isfinite(r) for r in rates):
            raise ValueError(f"body rates {rates} not finite")
        return OffboardSetpoint(t_us, None, rates, thrust)
    w, x, y, z = msg.q
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not abs(norm - 1.0) <= NORM_TOLERANCE:
        raise ValueError(f"attitude quaternion {tuple(msg.q)} has norm {norm:.6g}, not 1")
    return OffboardSetpoint(t_us, (w / norm, x / norm, y / norm, z / norm), None, thrust)


class Offboard:
    """Set-point bookkeeping on the wall clock of ``GroundLink.service(now_s)``."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.last_s: float | None = None  # wall time of the last accepted set point
        self._last_complaint_s = -math.inf

    def recent(self, now_s: float) -> bool:
        return self.last_s is not None and now_s - self.last_s <= self.timeout_s

    def accept(self, now_s: float) -> None:
        self.last_s = now_s

    def may_complain(self, now_s: float) -> bool:
        """True at most once a second (STATUSTEXT for refused set points)."""
        if now_s - self._last_complaint_s >= 1.0:
            self._last_complaint_s = now_s
            return True
        return False
