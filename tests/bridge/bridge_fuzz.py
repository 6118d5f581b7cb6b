"""Generator of fuzzed MAVLink traffic for the parser tests: valid frames interleaved with
random and mutated ones, and the exact expectation (which records must come out, how many
bytes must be skipped).

Every mutation is one MAVLink 2's CRC-16 is guaranteed to catch (single bursts of at most
16 flipped bits, a changed checksum, an id outside the dialect, flags with unknown bits) or
one whose checksum window, read in the final stream, is checked here not to match by
chance (truncations and wrong lengths read their declared length from the following bytes:
about one in 65536 such windows would pass any CRC-16 and are re-drawn).
"""

from __future__ import annotations

import math
import random
import struct
from dataclasses import dataclass, field

from bridge_helpers import decode
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge.codec import Encoder
from hil_bridge.records import ActuatorFrame, GpsFrame, GroundTruthFrame, SensorFrame
from hil_bridge.wire import CRC_EXTRA, crc_x25

KINDS = ("random", "bitflip", "truncate", "badcrc", "unknown_id", "wrong_len", "bad_flags", "nan")


@dataclass
class Item:
    data: bytes
    kind: str  # "valid" or one of KINDS
    record: object = None  # what a valid item must decode to


@dataclass
class Traffic:
    items: list[Item] = field(default_factory=list)

    @property
    def stream(self) -> bytes:
        return b"".join(i.data for i in self.items)

    def expected_records(self) -> list:
        return [i.record for i in self.items if i.kind == "valid"]

    def bad_bytes(self) -> int:
        return sum(len(i.data) for i in self.items if i.kind not in ("valid", "nan"))

    def framed_bytes(self) -> int:
        return sum(len(i.data) for i in self.items if i.kind in ("valid", "nan"))

    def count(self, kind: str) -> int:
        return sum(1 for i in self.items if i.kind == kind)


def _rand_valid(rng: random.Random, enc: Encoder, t: int) -> Item:
    r = rng.random()
    if r < 0.4:
        rec = SensorFrame(
            t, (rng.uniform(-20, 20), rng.uniform(-20, 20), -9.8), (rng.gauss(0, 1),) * 3,
            (0.2, 0.0, 0.4), 1013.0, 0.0, 10.0, 20.0, rng.choice([0x3F, 0x1FFF]), 0,
        )  # fmt: skip
        frame = enc.sensor(rec)
        return Item(frame, "valid", decode(frame))
    if r < 0.75:
        rec = ActuatorFrame(t, tuple(rng.random() for _ in range(4)) + (0.0,) * 12, 129, 1)
    elif r < 0.85:
        rec = GpsFrame(t, 47.0 + rng.random(), 8.0, 500.0, (1.0, 2.0, 0.0), 2.2, None, 0.5, 0.7)
    elif r < 0.95:
        rec = GroundTruthFrame(t, (1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.3), 47.0, 8.0, 500.0,
                               (0.0, 0.0, 0.0), (0.0, 0.0, -9.8))  # fmt: skip
    else:
        hb = mavlink.MAVLink_heartbeat_message(2, 12, rng.getrandbits(8), t & 0xFFFF, 4, 3)
        frame = enc.encode(hb)
        return Item(frame, "valid", ("HEARTBEAT", hb.base_mode, hb.custom_mode))
    frame = enc.encode(rec)
    return Item(frame, "valid", decode(frame))


def _template(rng: random.Random, enc: Encoder, t: int) -> bytes:
    return _rand_valid(rng, enc, t).data


def _mutate(rng: random.Random, enc: Encoder, t: int, kind: str) -> Item:
    if kind == "random":
        n = rng.randint(1, 300)
        data = rng.randbytes(n)
        return Item(data, kind)
    f = bytearray(_template(rng, enc, t))
    if kind == "bitflip":
        start = rng.randrange(1, len(f) * 8 - 16)  # never the magic byte
        for b in range(start, start + rng.randint(1, 16)):
            if rng.random() < 0.6 or b == start:
                f[b // 8] ^= 1 << (b % 8)
    elif kind == "truncate":
        f = f[: rng.randint(1, len(f) - 1)]
    elif kind == "badcrc":
        f[-2] ^= rng.randint(1, 255)
    elif kind == "unknown_id":
        while (msgid := rng.getrandbits(24)) in CRC_EXTRA:
            pass
        f[7:10] = msgid.to_bytes(3, "little")
        crc = crc_x25(bytes(f[1:-2]) + bytes((rng.getrandbits(8),)))
        f[-2:] = struct.pack("<H", crc)
    elif kind == "wrong_len":
        f[1] = (f[1] + rng.randint(1, 254)) % 256
    elif kind == "bad_flags":
        f[2] |= rng.choice([2, 4, 0x80, 0xFE])
    elif kind == "nan":
        bad = rng.choice([math.nan, math.inf, -math.inf])
        if rng.random() < 0.5:
            rec = SensorFrame(t, (bad, 0.0, -9.8), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1013.0,
                              0.0, 0.0, 20.0, 0x3F, 0)  # fmt: skip
        else:
            rec = ActuatorFrame(t, (0.5, bad, 0.5, 0.5) + (0.0,) * 12, 129, 1)
        return Item(enc.encode(rec), kind)
    return Item(bytes(f), kind)


def _window_passes(stream: bytes, o: int) -> bool:
    """Would a candidate frame at offset o, read with its declared length, pass its CRC?"""
    if len(stream) - o < 10 or stream[o] != 0xFD or stream[o + 2] & ~1:
        return False
    extra = CRC_EXTRA.get(stream[o + 7] | stream[o + 8] << 8 | stream[o + 9] << 16)
    if extra is None:
        return False
    ln = stream[o + 1]
    total = ln + 12 + (13 if stream[o + 2] & 1 else 0)
    if len(stream) - o < total:
        return False
    crc = crc_x25(stream[o + 1 : o + ln + 10] + extra)
    return crc == (stream[o + ln + 10] | stream[o + ln + 11] << 8)


def make_traffic(n_bad: int, seed: int) -> Traffic:
    """``n_bad`` bad items, each followed by 0-2 valid frames; ends with a valid frame."""
    rng = random.Random(seed)
    enc = Encoder(1, 200)
    tr = Traffic()
    t = 0
    for _ in range(n_bad):
        t += 1000
        kind = rng.choice(KINDS)
        tr.items.append(_mutate(rng, enc, t, kind))
        for _ in range(rng.choice((0, 1, 1, 2))):
            t += 1000
            tr.items.append(_rand_valid(rng, enc, t))
    tr.items.append(_rand_valid(rng, enc, t + 1000))
    # re-draw the rare bad items whose declared window passes the CRC by chance
    while True:
        stream = tr.stream
        offsets, o = [], 0
        for it in tr.items:
            offsets.append(o)
            o += len(it.data)
        fixed = False
        for k, it in enumerate(tr.items):
            if it.kind not in ("valid", "nan") and _window_passes(stream, offsets[k]):
                tr.items[k] = Item(bytes(len(it.data)), "random")  # zeros: no magic byte
                fixed = True
        if not fixed:
            return tr
