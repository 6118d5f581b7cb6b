"""MAVLink 2 on the wire: the frame layout, the checksum and the one header/CRC check.

    0xFD | len | incompat | compat | seq | sysid | compid | msgid (3 B LE) | payload | crc (2 B LE)
    [| link_id | timestamp (6 B LE) | signature (6 B)]   when incompat bit 0 (signed) is set

The checksum is CRC-16/MCRF4XX (X.25) over everything after the magic byte plus the
message's ``crc_extra`` byte; it is computed by ``fastcrc`` (Rust), the implementation
pymavlink itself uses, with a table-driven pure-Python fallback. Message ids, ``crc_extra``
and payload sizes come from ``pymavlink.dialects.v20.common``.

``frame_check`` is the one place that says whether bytes hold a whole, valid frame: the
stream parser (``hil_bridge.framing``), the link's one-frame fast path and its hello test
(``hil_bridge.link``) all ask it.

Pure module: no I/O, no clock.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

MAGIC_V2 = 0xFD
HEADER_LEN = 10
SIGNATURE_LEN = 13  # link id (1) + timestamp (6) + signature (6)
IFLAG_SIGNED = 0x01
MAX_PAYLOAD_LEN = 255

# crc_extra of every message of the dialect, as one byte ready to append.
CRC_EXTRA: dict[int, bytes] = {
    msgid: bytes((cls.crc_extra,)) for msgid, cls in mavlink.mavlink_map.items()
}
# Full (untruncated) payload length of every message of the dialect.
PAYLOAD_LEN: dict[int, int] = {
    msgid: cls.unpacker.size for msgid, cls in mavlink.mavlink_map.items()
}


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
        table.append(crc)
    return tuple(table)


_TABLE = _crc_table()


def crc_x25_python(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of ``data`` (reflected poly 0x1021, init 0xFFFF): the MAVLink checksum."""
    table = _TABLE
    for b in data:
        crc = (crc >> 8) ^ table[(crc ^ b) & 0xFF]
    return crc


crc_x25: Callable[..., int] = mavlink.mcrf4xx if mavlink.mcrf4xx is not None else crc_x25_python


def frame_msgid(frame: bytes) -> int:
    """Message id of a MAVLink 2 frame."""
    return frame[7] | frame[8] << 8 | frame[9] << 16


# What ``frame_check`` says when it finds no whole valid frame.
FRAME_INCOMPLETE = 0  # more bytes are needed to tell
FRAME_BAD_FLAGS = -1  # an incompat flag other than "signed"
FRAME_UNKNOWN_MSGID = -2  # not in the dialect: no crc_extra to check the checksum with
FRAME_BAD_CRC = -3

_crc = crc_x25
_extras = CRC_EXTRA
_HEAD = struct.Struct("<xBBxxxxHB")  # len, incompat flags, message id (low 16 bits, high 8)
_UNKNOWN_FLAGS = 0xFF & ~IFLAG_SIGNED


def frame_check(buf: bytes | bytearray, j: int, n: int) -> int:
    """Length [B] of the whole, valid MAVLink 2 frame starting at ``buf[j]`` (a magic byte,
    the caller's check) within ``buf[:n]``, signature block included; else one of the
    ``FRAME_*`` codes (<= 0). The checks run in this order: incompat flags (known after 3
    bytes), message id (after 10), length (incomplete), checksum."""
    left = n - j
    if left < 10:
        if left >= 3 and buf[j + 2] & _UNKNOWN_FLAGS:
            return FRAME_BAD_FLAGS
        return FRAME_INCOMPLETE
    ln, flags, id_lo, id_hi = _HEAD.unpack_from(buf, j)
    if flags & _UNKNOWN_FLAGS:
        return FRAME_BAD_FLAGS
    msgid = id_lo | id_hi << 16
    if msgid not in _extras:  # (``in`` then ``[]``: cheaper than ``.get`` on this path)
        return FRAME_UNKNOWN_MSGID
    end = j + ln + 10  # the checksum
    total = ln + 12 + (SIGNATURE_LEN if flags else 0)
    if left < total:
        return FRAME_INCOMPLETE
    if _crc(buf[j + 1 : end] + _extras[msgid]) != (buf[end] | buf[end + 1] << 8):
        return FRAME_BAD_CRC
    return total
