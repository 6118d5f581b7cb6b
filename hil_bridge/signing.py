"""MAVLink 2 message signing, compatible with pymavlink ``setup_signing``.

A signed frame has incompat flag bit 0 set and ends with a 13-byte block:

    link_id (1 B) | timestamp (6 B LE, 10 µs units since 2015-01-01 00:00 UTC) | signature (6 B)

where signature = first 6 bytes of SHA-256(secret_key ‖ frame up to and including the
timestamp). The sender's timestamp never goes backwards: it is max(previous + 1, wall
clock), as the MAVLink 2 signing spec asks, and it also follows timestamps received with a
good signature (as pymavlink does).

On receive (``Verifier.check``): the signature must match our key, else the frame is a bad
signature (signed with another key, or forged: its timestamp cannot be trusted, so it is never
judged a replay); then, per stream (link_id, sysid, compid) as in pymavlink's
``check_signature``: a timestamp not newer than the stream's last one is a replay; a new
stream more than one minute behind our own timestamp is a replay. Unlike pymavlink, a
stream's timestamp is only advanced by a frame whose signature is good, so a forged frame
cannot lock out the real sender.

The secret key is 32 bytes, given as bytes, as 64 hex digits, or as a file holding either.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import struct
import time
from collections.abc import Callable
from pathlib import Path

SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z
NEW_STREAM_TOLERANCE = 6_000_000  # one minute in 10 µs units
KEY_LEN = 32

_TS = struct.Struct("<Q")


def signing_timestamp_now(clock: Callable[[], float] = time.time) -> int:
    """Current time in the signing timestamp unit (10 µs since 2015-01-01)."""
    return int((max(clock(), SIGNING_EPOCH_UNIX_S) - SIGNING_EPOCH_UNIX_S) * 100_000)


def load_key(spec: bytes | str | os.PathLike) -> bytes:
    """The 32-byte secret key from bytes, 64 hex digits, or a file holding 32 raw bytes or
    64 hex digits. Anything else raises ``ValueError`` saying what was expected."""
    if isinstance(spec, bytes | bytearray):
        if len(spec) != KEY_LEN:
            raise ValueError(f"signing key must be {KEY_LEN} bytes, got {len(spec)}")
        return bytes(spec)
    text = os.fspath(spec)
    stripped = text.strip()
    if len(stripped) == 2 * KEY_LEN:
        try:
            return bytes.fromhex(stripped)
        except ValueError:
            pass
    path = Path(text).expanduser()
    if path.is_file():
        raw = path.read_bytes()
        if len(raw) == KEY_LEN:
            return raw
        try:
            hex_text = raw.decode("ascii").strip()
            key = bytes.fromhex(hex_text)
        except (UnicodeDecodeError, ValueError):
            key = b""
        if len(key) == KEY_LEN:
            return key
        raise ValueError(
            f"signing key file {path} must hold {KEY_LEN} raw bytes or {2 * KEY_LEN} hex digits "
            f"(it holds {len(raw)} bytes)"
        )
    shown = f"{text[:20]!r}..." if len(text) > 20 else repr(text)
    raise ValueError(
        f"signing key {shown} is neither {2 * KEY_LEN} hex digits nor an existing file"
    )


@dataclasses.dataclass(frozen=True)
class SigningConfig:
    """Signing of one link.

    key : 32-byte secret (see ``load_key`` for the accepted spellings).
    link_id : 0..255, our outgoing link id.
    sign_outgoing : sign every frame we send.
    accept_unsigned : let unsigned frames through (signed ones are still checked); default
        False, so with a key set unsigned frames are dropped and counted.
    """

    key: bytes
    link_id: int = 0
    sign_outgoing: bool = True
    accept_unsigned: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "key", load_key(self.key))
        if not isinstance(self.link_id, int) or not 0 <= self.link_id <= 255:
            raise ValueError(f"signing link_id must be 0..255, got {self.link_id!r}")

    @classmethod
    def coerce(cls, spec: SigningConfig | bytes | str | os.PathLike | None) -> SigningConfig | None:
        """A config from a config, a key (bytes, hex, file) or None (no signing)."""
        if spec is None or isinstance(spec, SigningConfig):
            return spec
        return cls(key=load_key(spec))


class SigningState:
    """Our timestamp, shared by the signer and the verifier of one link."""

    __slots__ = ("clock", "timestamp")

    def __init__(
        self, clock: Callable[[], float] = time.time, initial_timestamp: int | None = None
    ):
        self.clock = clock
        self.timestamp = (
            signing_timestamp_now(clock) if initial_timestamp is None else initial_timestamp
        )


class Signer:
    """Appends the signature block to complete frames whose signed flag is already set."""

    __slots__ = ("_key_hash", "_link", "state")

    def __init__(self, key: bytes, link_id: int, state: SigningState):
        self._key_hash = hashlib.sha256(load_key(key))
        self._link = bytes((link_id,))
        self.state = state

    def sign(self, frame: bytes) -> bytes:
        st = self.state
        ts = max(st.timestamp + 1, signing_timestamp_now(st.clock))
        st.timestamp = ts
        tail = self._link + _TS.pack(ts)[:6]
        h = self._key_hash.copy()
        h.update(frame)
        h.update(tail)
        return frame + tail + h.digest()[:6]


class Verifier:
    """Checks signed frames: returns 'ok', 'bad_signature' or 'replay'."""

    __slots__ = ("_key_hash", "state", "streams")

    def __init__(self, key: bytes, state: SigningState):
        self._key_hash = hashlib.sha256(load_key(key))
        self.state = state
        self.streams: dict[tuple[int, int, int], int] = {}

    def check(self, frame: bytes) -> str:
        """``frame`` is a complete signed MAVLink 2 frame (flag set, 13-byte block at the end)."""
        h = self._key_hash.copy()
        h.update(frame[:-6])
        if h.digest()[:6] != frame[-6:]:
            return "bad_signature"  # another key (or forged): its timestamp means nothing
        ts = int.from_bytes(frame[-12:-6], "little")
        key = (frame[-13], frame[5], frame[6])
        last = self.streams.get(key)
        if last is not None:
            if ts <= last:
                return "replay"
        elif ts + NEW_STREAM_TOLERANCE < self.state.timestamp:
            return "replay"
        self.streams[key] = ts
        if ts > self.state.timestamp:
            self.state.timestamp = ts
        return "ok"


class RejectNotice:
    """What a link's signing rejects tell its user: a line when they first come, then at
    most one every ``interval_s`` [s] while more keep coming (with the counts since the last
    line). ``due(counters, now_s)`` takes live ``LinkCounters`` and a clock reading [s]."""

    __slots__ = ("_next_s", "_seen", "interval_s")

    def __init__(self, interval_s: float = 10.0):
        self.interval_s = interval_s
        self._seen = (0, 0, 0)
        self._next_s = -float("inf")

    def due(self, counters, now_s: float) -> str | None:
        seen = (counters.bad_signature_rejects, counters.unsigned_rejects,
                counters.replay_rejects)
        if seen == self._seen or now_s < self._next_s:
            return None
        bad, unsigned, replay = (a - b for a, b in zip(seen, self._seen, strict=True))
        self._seen, self._next_s = seen, now_s + self.interval_s
        parts = []
        if bad:
            parts.append(f"{bad} signed with another key (is the signing key the peer's?)")
        if unsigned:
            parts.append(f"{unsigned} unsigned (the peer has no signing key)")
        if replay:
            parts.append(f"{replay} replayed (timestamps not newer than the last)")
        return "refused frames: " + "; ".join(parts)
