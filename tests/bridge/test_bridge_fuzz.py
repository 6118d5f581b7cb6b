"""Fuzz: 100,000 random and mutated frames interleaved with valid traffic.

GIVEN a stream of valid frames (HIL records and HEARTBEATs) interleaved with 100,000 bad
items: random bytes, bit-flip bursts, truncations, bad checksums, ids outside the dialect,
wrong length fields, unknown incompat flags, and well-formed frames carrying NaN/inf values
WHEN it goes through a MavLink in random-sized chunks (a TCP or serial stream), or one item
per datagram (UDP)
THEN no exception escapes, every valid frame comes out once and in order, every NaN/inf
frame is counted as an invalid value, and every byte of every bad item is counted as
skipped: bytes in = bytes of well-formed frames + bytes skipped + bytes still buffered.
"""

from __future__ import annotations

import random

from bridge_fuzz import make_traffic

from hil_bridge import MavLink


class ChunkedStream:
    """A receive-only stream transport handing out ``data`` in random-sized chunks."""

    is_datagram = False

    def __init__(self, chunks: list[bytes], datagram: bool = False):
        self.url = "test:stream"
        self.peer = "test"
        self.generation = 1
        self.is_datagram = datagram
        self._chunks = chunks
        self._i = 0

    def recv(self, timeout_s: float) -> bytes | None:
        if self._i >= len(self._chunks):
            return None
        self._i += 1
        return self._chunks[self._i - 1]

    def send(self, data: bytes) -> bool:
        return False

    def close(self) -> None:
        pass

    @property
    def done(self) -> bool:
        return self._i >= len(self._chunks)


def _normalise(item):
    if hasattr(item, "get_type"):
        return (item.get_type(), item.base_mode, item.custom_mode)
    return item


def _run(transport) -> tuple[list, MavLink]:
    link = MavLink(transport, 1, 1)
    out = []
    while not transport.done:
        out.extend(_normalise(i) for i in link.recv(0.0))
    return out, link


def test_fuzzed_stream_delivers_every_valid_frame_and_counts_every_bad_byte():
    traffic = make_traffic(100_000, seed=20240607)
    stream = traffic.stream
    rng = random.Random(7)
    chunks, o = [], 0
    while o < len(stream):
        n = rng.choice((1, 7, 64, 300, 1500, 4096))
        chunks.append(stream[o : o + n])
        o += n
    got, link = _run(ChunkedStream(chunks))
    snap = link.counters.snapshot()
    assert got == traffic.expected_records()
    assert snap.invalid_values == traffic.count("nan")
    assert snap.bytes_in == len(stream)
    assert snap.bytes_skipped == traffic.bad_bytes()
    assert snap.bytes_in == traffic.framed_bytes() + snap.bytes_skipped + link._parser.pending
    # each kind of damage was seen by its counter
    assert snap.crc_errors > 0 and snap.unknown_msgid > 0 and snap.bad_flags > 0
    assert snap.truncated_frames > 0
    assert snap.parse_errors >= sum(traffic.count(k) for k in ("badcrc", "bad_flags", "unknown_id"))


def test_fuzzed_datagrams_deliver_every_valid_frame_and_count_every_bad_byte():
    # GIVEN 20,000 bad items, each datagram one item or one bad item glued to a valid one
    traffic = make_traffic(20_000, seed=99)
    chunks = [i.data for i in traffic.items]
    got, link = _run(ChunkedStream(chunks, datagram=True))
    snap = link.counters.snapshot()
    assert got == traffic.expected_records()
    assert snap.invalid_values == traffic.count("nan")
    assert snap.bytes_skipped == traffic.bad_bytes()
    assert link._parser.pending == 0  # a datagram never leaves a partial frame behind


def test_datagrams_of_several_frames_deliver_every_valid_frame_and_count_every_bad_byte():
    # GIVEN 20,000 bad items among valid frames, grouped 1 to 4 consecutive items a datagram
    # (one tick's frames back to back, sometimes followed or preceded by damage)
    traffic = make_traffic(20_000, seed=5)
    rng = random.Random(3)
    chunks, o = [], 0
    items = traffic.items
    while o < len(items):
        n = rng.randint(1, 4)
        chunks.append(b"".join(i.data for i in items[o : o + n]))
        o += n
    # WHEN they go through a link
    got, link = _run(ChunkedStream(chunks, datagram=True))
    snap = link.counters.snapshot()
    # THEN every valid frame comes out once and in order, every bad byte is counted
    assert got == traffic.expected_records()
    assert snap.invalid_values == traffic.count("nan")
    assert snap.bytes_skipped == traffic.bad_bytes()
    assert link._parser.pending == 0
