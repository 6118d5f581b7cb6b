"""``MavLink``: a transport plus MAVLink 2 framing, signing, counters and the tlog.

    link = MavLink(open_transport("tcpin:127.0.0.1:4560"), system_id=1, component_id=200)
    link.send(sensor_frame)                 # HIL records: fast codec; others: pymavlink
    for item in link.recv(0.01): ...        # records and pymavlink messages, garbage counted

Receiving, in order: the stream parser frames the bytes (garbage, bad CRC, unknown ids
counted and skipped, see ``hil_bridge.framing``); each frame goes to the tlog; with a
signing key, unsigned (unless allowed), badly signed and replayed frames are dropped and
counted; frames from another system id than the peer's (the first one heard, or
``peer_system_id``) are dropped and counted; sequence gaps are counted as lost frames (a
frame that arrives late, reordered, is taken off the count again; duplicates are not losses); HIL
frames are decoded by the fast codec and dropped if a used value is NaN/inf; every other
message of the common dialect is decoded by pymavlink. Nothing raises on bad input.

When the transport serves a new peer (``transport.generation`` changes), the parser is
emptied, the system-id lock and the sequence tracking are reset and ``generation`` of the
link goes up, so the lockstep ends can reset too.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.codec import Encoder
from hil_bridge.counters import LinkCounters
from hil_bridge.decode import FAST_DECODERS, INVALID
from hil_bridge.framing import FrameParser
from hil_bridge.signing import Signer, SigningConfig, SigningState, Verifier
from hil_bridge.tlog import TlogWriter
from hil_bridge.wire import IFLAG_SIGNED, MAGIC_V2, frame_check

_FAST = FAST_DECODERS
_INVALID = INVALID
_MISSING_MAX = 4096  # lost sequence numbers remembered, so that a late frame is not a loss
HELLO_MSG_IDS = frozenset({
    mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS,
    mavlink.MAVLINK_MSG_ID_HIL_SENSOR, mavlink.MAVLINK_MSG_ID_HIL_GPS,
    mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION,
})  # fmt: skip


class MavLink:
    """One MAVLink 2 endpoint on a transport.

    transport : a ``hil_bridge.transport`` object (``open_transport``, ``memory_pair``).
    system_id, component_id : our ids (plant 1/200, vehicle 1/1 on the HIL link).
    signing : None, a ``SigningConfig``, or a key (32 bytes, 64 hex digits, or a key file).
    tlog_path : write every frame of the link, both directions, to this ``.tlog``.
    peer_system_id : accept only this system id; None locks onto the first one heard.
    tlog_flush_frames, tlog_flush_interval_s : how often the tlog reaches the file.
    tlog_clock : the tlog's time stamps: "sim" (default), the log's start plus the simulation
        time set by ``log_time_us`` (the lockstep ends do it on each tick); "wall".
    """

    def __init__(
        self,
        transport: Any,
        system_id: int = 1,
        component_id: int = 200,
        signing: SigningConfig | bytes | str | os.PathLike | None = None,
        tlog_path: str | os.PathLike | None = None,
        *,
        peer_system_id: int | None = None,
        tlog_flush_frames: int = 64,
        tlog_flush_interval_s: float = 0.1,
        tlog_clock: str = "sim",
    ):
        self.transport = transport
        self.counters = LinkCounters(transport)
        cfg = SigningConfig.coerce(signing)
        self.signing = cfg
        signer = None
        self._verifier: Verifier | None = None
        self._accept_unsigned = True
        if cfg is not None:
            state = SigningState()
            if cfg.sign_outgoing:
                signer = Signer(cfg.key, cfg.link_id, state)
            self._verifier = Verifier(cfg.key, state)
            self._accept_unsigned = cfg.accept_unsigned
        self.encoder = Encoder(system_id, component_id, signer)
        self._parser = FrameParser(self.counters)
        self._pbuf = self._parser._buf  # read-only peek: is a partial frame buffered?
        self._unsigned_fast = self._verifier is None
        self._tlog = (
            TlogWriter(
                tlog_path, flush_frames=tlog_flush_frames, flush_interval_s=tlog_flush_interval_s,
                clock=tlog_clock,
            )
            if tlog_path
            else None
        )
        self._mav = mavlink.MAVLink(None, system_id, component_id)
        if peer_system_id is not None and not 0 <= peer_system_id <= 255:
            raise ValueError(f"peer_system_id must be 0..255, got {peer_system_id}")
        self._fixed_peer = peer_system_id
        self.peer_system_id = peer_system_id
        self._seq: dict[int, int] = {}
        self._missing: dict[int, int] = {}  # (sysid, compid, seq) of lost frames -> frames_in
        self._tgen = transport.generation
        self.generation = 0
        self._datagram = bool(transport.is_datagram)
        self._encode = self.encoder.encode
        self.had_data = False  # did the last recv read any bytes (even garbage)?
        if hasattr(transport, "accept_peer") and transport.accept_peer is None:
            transport.accept_peer = self.is_hello  # a UDP server: who may become its peer

    @property
    def system_id(self) -> int:
        return self.encoder.system_id

    @property
    def component_id(self) -> int:
        return self.encoder.component_id

    @property
    def peer_lost(self) -> bool:
        """The transport lost its peer and serves no new one yet."""
        t = self.transport
        return t.peer is None and getattr(t, "peer_losses", 0) > 0

    def is_hello(self, data: bytes) -> bool:
        """Does this datagram hold a whole, CRC-valid MAVLink 2 frame of the HIL link
        (``HELLO_MSG_IDS``) from the expected system (``peer_system_id``: fixed, or the one
        the link locked onto; signed when unsigned frames are refused)? Only such a sender
        may become a server's peer."""
        n, i = len(data), 0
        while i + 12 <= n:
            if data[i] != MAGIC_V2:
                i = data.find(b"\xfd", i + 1)
                if i < 0:
                    return False
                continue
            if (
                frame_check(data, i, n) > 0
                and data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16 in HELLO_MSG_IDS
                and (self.peer_system_id is None or data[i + 5] == self.peer_system_id)
                and (self._accept_unsigned or data[i + 2] & IFLAG_SIGNED)
            ):
                return True
            i += 1
        return False

    # ------------------------------------------------------------------ sending

    def send(self, item: Any) -> bool:
        """Frame and send one record or pymavlink message; False if the transport dropped it
        (counted in ``send_failures``). Bad records raise ``ValueError`` (``EncodeError``)."""
        return self.send_frame(self._encode(item))

    def send_many(self, items: Iterable[Any]) -> bool:
        """Send several items in one transport write (one datagram over UDP)."""
        enc = self._encode
        return self.send_frames([enc(i) for i in items])

    @property
    def tlog(self) -> TlogWriter | None:
        return self._tlog

    def log_time_us(self, t_us: int) -> None:
        """The simulation time [µs] of the frames that follow (the tlog's "sim" clock)."""
        if self._tlog is not None:
            self._tlog.sim_time_us = t_us

    def send_frames(self, frames: list[bytes]) -> bool:
        """Send already framed frames in one transport write."""
        if not frames:
            return True
        data = b"".join(frames) if len(frames) > 1 else frames[0]
        c = self.counters
        if self.transport.send(data):
            c.frames_out += len(frames)
            c.bytes_out += len(data)
            if self._tlog is not None:
                for f in frames:
                    self._tlog.write(f)
            return True
        c.send_failures += len(frames)
        return False

    def send_frame(self, frame: bytes) -> bool:
        """Send an already framed MAVLink 2 frame as is (tests, relays)."""
        c = self.counters
        if self.transport.send(frame):
            c.frames_out += 1
            c.bytes_out += len(frame)
            if self._tlog is not None:
                self._tlog.write(frame)
            return True
        c.send_failures += 1
        return False

    # ------------------------------------------------------------------ receiving

    def recv(self, timeout_s: float) -> list[Any]:
        """Records and messages received within ``timeout_s`` (one transport read); an empty
        list on timeout or when everything read was garbage (counted)."""
        t = self.transport
        data = t.recv(timeout_s)
        if t.generation != self._tgen:
            self._new_peer()
        if data is None:
            self.had_data = False
            if self._tlog is not None:
                self._tlog.flush_if_due()
            return []
        self.had_data = True
        c = self.counters
        n = len(data)
        c.bytes_in += n
        # Fast path: one whole unsigned HIL frame and nothing buffered (the lockstep case).
        if (
            n >= 12 and self._unsigned_fast and not self._pbuf and data[0] == MAGIC_V2
            and frame_check(data, 0, n) == n
        ):
            dec = _FAST.get(data[7] | data[8] << 8 | data[9] << 16)
            if dec is not None:
                item = self._admit(data, dec)
                return [] if item is None else [item]
        frames = self._parser.feed(data, self._datagram)
        if not frames:
            return []
        out = []
        for f in frames:
            item = self._accept(f)
            if item is not None:
                out.append(item)
        return out

    def _seq_jump(self, key: int, seq: int, last: int) -> None:
        """A sequence number that does not follow ``last``: ahead (< 128 on), the frames in
        between are counted lost and remembered; behind, a remembered one is late, not lost
        (reordered: uncounted again), anything else a duplicate. The newest stays ``last``."""
        c = self.counters
        gap = (seq - last - 1) & 0xFF
        if gap < 128:
            c.seq_lost += gap
            self._seq[key] = seq
            missing = self._missing
            if len(missing) > _MISSING_MAX:
                missing.clear()  # a link losing this much: late frames count as lost
            n = c.frames_in
            for k in range(1, gap + 1):
                missing[key << 8 | (last + k) & 0xFF] = n
        else:
            n = self._missing.pop(key << 8 | seq, None)
            if n is not None and c.frames_in - n < 128:
                c.seq_lost -= 1

    def _new_peer(self) -> None:
        self._tgen = self.transport.generation
        self._parser.reset()
        self._seq.clear()
        self._missing.clear()
        self.peer_system_id = self._fixed_peer
        self.generation += 1

    def _accept(self, frame: bytes) -> Any:
        """Signature check, then ``_admit``; None if the frame is dropped (counted)."""
        c = self.counters
        v = self._verifier
        if v is not None:
            if frame[2] & IFLAG_SIGNED:
                verdict = v.check(frame)
                if verdict != "ok":
                    if self._tlog is not None:
                        self._tlog.write(frame)
                    if verdict == "replay":
                        c.replay_rejects += 1
                    else:
                        c.bad_signature_rejects += 1
                    return None
            elif not self._accept_unsigned:
                if self._tlog is not None:
                    self._tlog.write(frame)
                c.unsigned_rejects += 1
                return None
        return self._admit(frame, _FAST.get(frame[7] | frame[8] << 8 | frame[9] << 16))

    def _admit(self, frame: bytes, dec: Any) -> Any:
        """Tlog, peer system id, sequence, decode; None if dropped (counted)."""
        c = self.counters
        if self._tlog is not None:
            self._tlog.write(frame)
        sysid = frame[5]
        peer = self.peer_system_id
        if peer is None:
            self.peer_system_id = sysid
        elif sysid != peer:
            c.foreign_sysid += 1
            return None
        key = sysid << 8 | frame[6]
        last = self._seq.get(key)
        if last is None or frame[4] == (last + 1) & 0xFF:
            self._seq[key] = frame[4]
        else:
            self._seq_jump(key, frame[4], last)
        c.frames_in += 1
        if dec is not None:
            item = dec(frame)
            if item is _INVALID:
                c.invalid_values += 1
                return None
            return item
        try:
            return self._mav.decode(bytearray(frame))
        except Exception:  # pymavlink raises MAVError and others on odd payloads
            c.decode_errors += 1
            return None

    # ------------------------------------------------------------------ lifetime

    def flush(self) -> None:
        if self._tlog is not None:
            self._tlog.flush()

    def close(self) -> None:
        """Flush and close the tlog, then the transport."""
        if self._tlog is not None:
            self._tlog.close()
        self.transport.close()

    def __enter__(self) -> MavLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"<MavLink {self.transport.url} sysid={self.system_id} compid={self.component_id}"
            f"{' signed' if self.signing else ''}>"
        )
