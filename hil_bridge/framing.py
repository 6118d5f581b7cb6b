"""MAVLink 2 stream parser that resynchronises on garbage and never loses a valid frame to it.

``FrameParser.feed(data)`` returns the complete, CRC-checked frames in ``data`` (plus what
was buffered before) as ``bytes``; everything else is counted and skipped, never raised:

* bytes before a 0xFD magic are skipped (``bytes_skipped``);
* a candidate whose incompat flags hold an unknown bit (``bad_flags``), whose message id is
  not in the common dialect (``unknown_msgid``; its checksum cannot be checked without the
  id's ``crc_extra``) or whose checksum fails (``crc_errors``) is rejected, and the search
  restarts one byte after its magic: a wrong length field or a frame cut short can never
  swallow the valid frame that follows;
* a candidate still incomplete while a complete valid frame already follows it in the
  buffer was cut short (``truncated_frames``) and is skipped; at the end of a datagram (UDP,
  memory) any incomplete rest is cut short too, so a stream never waits for bytes that will
  not come.

MAVLink 1 frames (0xFE) are not accepted on the HIL link (PX4 and Gazebo force MAVLink 2);
their bytes are skipped. Invariant, checked by the fuzz test: every byte fed is either in a
delivered frame, counted in ``bytes_skipped``, or still buffered (``pending``).

Pure module: no I/O, no clock.
"""

from __future__ import annotations

from typing import Any

from hil_bridge.wire import (
    FRAME_BAD_FLAGS,
    FRAME_UNKNOWN_MSGID,
    MAGIC_V2,
    frame_check,
)


class FrameParser:
    """Incremental MAVLink 2 framer.

    counters : object with integer attributes ``crc_errors, truncated_frames, bad_flags,
        unknown_msgid, bytes_skipped`` (a ``LinkCounters``), incremented in place.
    """

    __slots__ = ("_buf", "counters")

    def __init__(self, counters: Any):
        self._buf = bytearray()
        self.counters = counters

    @property
    def pending(self) -> int:
        """Bytes buffered, waiting for the rest of a frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes (the peer changed); they are counted as skipped."""
        self.counters.bytes_skipped += len(self._buf)
        self._buf.clear()

    def feed(self, data: bytes, end_of_message: bool = False) -> list[bytes]:
        """Frames completed by ``data``; ``end_of_message`` says ``data`` ends a datagram."""
        buf = self._buf
        if not buf:
            # Fast path: exactly one complete, valid frame (one MAVLink frame per datagram).
            n = len(data)
            if n >= 12 and data[0] == MAGIC_V2:
                total = frame_check(data, 0, n)
                if total == n:
                    return [data if type(data) is bytes else bytes(data)]
                if total > 0:
                    return self._feed_frames(data, total, end_of_message)
        buf += data
        return self._scan(end_of_message)

    def _feed_frames(self, data: bytes, first: int, end_of_message: bool) -> list[bytes]:
        """Nothing buffered and several frames in ``data`` (one tick's datagram), the first
        ``first`` bytes long: the whole valid frames it starts with, back to back, are
        exactly what the scan would return first; only what follows them (garbage, a
        partial frame) goes to the scan."""
        if type(data) is not bytes:
            data = bytes(data)
        n = len(data)
        out = [data[:first]]
        i = first
        while n - i >= 12 and data[i] == MAGIC_V2:
            total = frame_check(data, i, n)
            if total <= 0:
                break
            out.append(data[i : i + total])
            i += total
        if i == n:
            return out
        self._buf += data[i:]
        return out + self._scan(end_of_message)

    def _scan(self, end_of_message: bool) -> list[bytes]:
        buf = self._buf
        c = self.counters
        out: list[bytes] = []
        n = len(buf)
        i = 0
        while i < n:
            j = buf.find(MAGIC_V2, i)
            if j < 0:
                c.bytes_skipped += n - i
                i = n
                break
            if j > i:
                c.bytes_skipped += j - i
                i = j
            total = frame_check(buf, j, n)
            if total > 0:  # a valid frame
                out.append(bytes(buf[j : j + total]))
                i = j + total
                continue
            if total == 0:  # incomplete
                if end_of_message or self._valid_frame_after(buf, j + 1, n):
                    c.truncated_frames += 1
                    c.bytes_skipped += 1
                    i = j + 1
                    continue
                break  # wait for more bytes
            # a rejected candidate: count why, resume right after its magic byte
            if total == FRAME_BAD_FLAGS:
                c.bad_flags += 1
            elif total == FRAME_UNKNOWN_MSGID:
                c.unknown_msgid += 1
            else:
                c.crc_errors += 1
            c.bytes_skipped += 1
            i = j + 1
        if i:
            del buf[:i]
        return out

    @staticmethod
    def _valid_frame_after(buf: bytearray, start: int, n: int) -> bool:
        """Is there a complete frame with a good checksum at or after ``start``?"""
        j = buf.find(MAGIC_V2, start)
        while 0 <= j <= n - 12:
            if frame_check(buf, j, n) > 0:
                return True
            j = buf.find(MAGIC_V2, j + 1)
        return False
