"""The ground link's counters: the snapshot record (``GroundLinkCounters``), the live ones
it increments, and its view of a ``hil_bridge`` link's counters.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from hil_bridge import MavLink


@dataclass(frozen=True)
class GroundLinkCounters:
    """A snapshot of the ground link's counters (``GroundLink.counters``).

    frames_in/out, bytes_out, bad_frames (CRC/garbage), signature_rejects (unsigned or badly
    signed frames with a signing key), send_errors: all links summed.
    unknown: messages of a type the ground link does not handle; not_for_us: addressed to
    another system/component; unexpected: out-of-protocol frames (an item nobody asked
    for, a HIL record). commands*: received / duplicates re-ACKed / UNSUPPORTED / refused.
    params_*: PARAM_VALUEs sent, sets accepted / refused, requests for unknown names.
    mission_*: uploads started, items received, refused or abandoned transfers, repeated
    items. setpoints*: SET_ATTITUDE_TARGET accepted / refused; offboard_losses: switches to
    HOLD. statustexts: STATUSTEXT messages sent. warnings_suppressed: refusals not reported
    again (one STATUSTEXT and log line per cause per ``WARN_INTERVAL_S``; each is still
    counted in its own counter). hil_yields: loop turns whose ground reading stopped early
    because a HIL frame was waiting (``GroundLink.hil_waiting``). ground_peers: peers heard
    in the last 5 s.
    """

    frames_in: int = 0
    frames_out: int = 0
    bytes_out: int = 0
    bad_frames: int = 0
    signature_rejects: int = 0
    send_errors: int = 0
    unknown: int = 0
    not_for_us: int = 0
    unexpected: int = 0
    commands: int = 0
    commands_duplicate: int = 0
    commands_unsupported: int = 0
    commands_refused: int = 0
    params_sent: int = 0
    params_set: int = 0
    params_rejected: int = 0
    params_unknown: int = 0
    mission_uploads: int = 0
    mission_items_in: int = 0
    mission_rejected: int = 0
    mission_duplicates: int = 0
    setpoints: int = 0
    setpoints_rejected: int = 0
    offboard_losses: int = 0
    statustexts: int = 0
    warnings_suppressed: int = 0
    hil_yields: int = 0
    ground_peers: int = 0


LINK_FIELDS = (
    "frames_in", "frames_out", "bytes_out", "bad_frames", "signature_rejects", "send_errors"
)
OWN_FIELDS = tuple(
    f.name for f in fields(GroundLinkCounters) if f.name not in LINK_FIELDS + ("ground_peers",)
)


def link_counts(link: MavLink) -> dict[str, int]:
    """The ground-link view of a ``hil_bridge`` link's counters."""
    c = link.counters
    return {
        "frames_in": c.frames_in,
        "frames_out": c.frames_out,
        "bytes_out": c.bytes_out,
        "bad_frames": c.crc_errors + c.truncated_frames + c.bad_flags + c.unknown_msgid
        + c.decode_errors,
        "signature_rejects": c.unsigned_rejects + c.bad_signature_rejects + c.replay_rejects,
        "send_errors": c.send_failures,
    }


class LiveCounters:
    """The counters the ground link increments itself (the links count the rest)."""

    __slots__ = OWN_FIELDS

    def __init__(self) -> None:
        for name in OWN_FIELDS:
            setattr(self, name, 0)
