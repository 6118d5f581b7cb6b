"""Per-link counters and the round-trip latency distribution.

``LinkCounters`` is the live, mutable tally one link increments on its hot path (plain slot
attributes: an increment costs about 40 ns). ``snapshot()`` freezes it, together with what
the transport counted (foreign peers, peer losses, unsent frames), into a
``LinkCountersSnapshot`` that runs print at the end and tests read.

``LatencyHistogram`` keeps the whole latency distribution in O(1) memory: exact in 100 ns
steps below 409.6 µs, then log-linear with 2048 steps per octave (relative error < 0.05 %),
so p50/p99/max of a 1 kHz run of any length are exact enough to judge a 0.5 ms target.

Pure module: no I/O, no clock (latencies are handed in as integer nanoseconds).
"""

from __future__ import annotations

import dataclasses
from typing import Any

_LIN = 4096  # linear buckets of 100 ns
_UNIT_NS = 100


class LatencyHistogram:
    """Distribution of latencies handed in as integer nanoseconds."""

    __slots__ = ("_lin", "_log", "count", "max_ns", "min_ns", "sum_ns")

    def __init__(self) -> None:
        self._lin = [0] * _LIN
        self._log: dict[tuple[int, int], int] = {}
        self.count = 0
        self.sum_ns = 0
        self.max_ns = 0
        self.min_ns = 0

    def record_ns(self, ns: int) -> None:
        if ns < 0:
            ns = 0
        v = ns // _UNIT_NS
        if v < _LIN:
            self._lin[v] += 1
        else:
            e = v.bit_length() - 12  # v >> e lies in [2048, 4096)
            k = (e, v >> e)
            self._log[k] = self._log.get(k, 0) + 1
        if self.count == 0 or ns < self.min_ns:
            self.min_ns = ns
        self.count += 1
        self.sum_ns += ns
        if ns > self.max_ns:
            self.max_ns = ns

    def merge(self, other: LatencyHistogram) -> None:
        for i, n in enumerate(other._lin):
            if n:
                self._lin[i] += n
        for k, n in other._log.items():
            self._log[k] = self._log.get(k, 0) + n
        if other.count:
            self.min_ns = other.min_ns if self.count == 0 else min(self.min_ns, other.min_ns)
            self.max_ns = max(self.max_ns, other.max_ns)
        self.count += other.count
        self.sum_ns += other.sum_ns

    def percentiles_us(self, ps: tuple[float, ...]) -> tuple[float, ...]:
        return tuple(self.percentile_us(p) for p in ps)

    def percentile_us(self, p: float) -> float:
        """Nearest-rank percentile ``p`` in [0, 100] [µs] (bucket's lower edge; NaN if empty)."""
        if not 0.0 <= p <= 100.0:
            raise ValueError(f"percentile must be in [0, 100], got {p}")
        if self.count == 0:
            return float("nan")
        rank = max(1, -(-self.count * p // 100))  # ceil(count * p / 100)
        seen = 0
        for i, n in enumerate(self._lin):
            if n:
                seen += n
                if seen >= rank:
                    return min(i * _UNIT_NS, self.max_ns) / 1000.0
        for e, m in sorted(self._log):
            seen += self._log[(e, m)]
            if seen >= rank:
                return min((m << e) * _UNIT_NS, self.max_ns) / 1000.0
        return self.max_ns / 1000.0

    @property
    def mean_us(self) -> float:
        return self.sum_ns / self.count / 1000.0 if self.count else float("nan")


_FIELDS = (
    # traffic
    "frames_in", "bytes_in", "frames_out", "bytes_out", "send_failures",
    # framing and decoding (garbage is counted and skipped)
    "crc_errors", "truncated_frames", "bad_flags", "unknown_msgid", "bytes_skipped",
    "decode_errors", "invalid_values", "seq_lost",
    # who may talk
    "foreign_sysid", "unexpected_msgid",
    # signing
    "unsigned_rejects", "bad_signature_rejects", "replay_rejects",
    # lockstep, simulator side
    "ticks_sent", "replies", "stale_replies", "duplicate_replies", "missing_replies",
    "late_replies", "resent_ticks",
    # lockstep, vehicle side
    "sensors_answered", "duplicate_sensor", "stale_sensor", "skipped_sensor", "repeated_answers",
)  # fmt: skip


class LinkCounters:
    """Live counters of one link (see ``_FIELDS``); ``latency`` is the round trip from a
    sensor frame's send to the receipt of the actuator frame that answers it."""

    __slots__ = (*_FIELDS, "latency", "_transport")

    def __init__(self, transport: Any = None) -> None:
        for f in _FIELDS:
            setattr(self, f, 0)
        self.latency = LatencyHistogram()
        self._transport = transport

    def snapshot(self) -> LinkCountersSnapshot:
        """A frozen copy, with the transport's own counts and the latency percentiles."""
        t = self._transport
        lat = self.latency
        return LinkCountersSnapshot(
            **{f: getattr(self, f) for f in _FIELDS},
            foreign_peer=getattr(t, "foreign_peer", 0),
            peer_connects=getattr(t, "peer_connects", 0),
            peer_losses=getattr(t, "peer_losses", 0),
            transport_drops=getattr(t, "dropped", 0),
            latency_count=lat.count,
            latency_p50_us=lat.percentile_us(50.0),
            latency_p99_us=lat.percentile_us(99.0),
            latency_max_us=lat.max_ns / 1000.0 if lat.count else float("nan"),
            latency_mean_us=lat.mean_us,
        )


@dataclasses.dataclass(frozen=True)
class LinkCountersSnapshot:
    """Counters of one link at one moment (every field an int except the latency figures).

    Traffic: frames/bytes in and out; ``send_failures`` frames the transport could not send
    (no peer yet, peer lost, buffer full). Garbage: ``crc_errors``, ``truncated_frames``
    (a frame cut short by the next one or by the end of a datagram), ``bad_flags`` (unknown
    MAVLink 2 incompat flags), ``unknown_msgid`` (id outside the common dialect),
    ``bytes_skipped`` (every byte not part of a delivered frame), ``decode_errors``,
    ``invalid_values`` (NaN/inf in a HIL record), ``seq_lost`` (gaps in the peer's sequence
    numbers; a frame that comes late, reordered, is taken off again; duplicates are not).
    Access: ``foreign_sysid`` (frames from another system id than the peer's),
    ``foreign_peer`` (datagrams from another address, or connections refused while a peer is
    served), ``unexpected_msgid`` (a HIL message going the wrong way), ``peer_connects`` /
    ``peer_losses``. Signing: ``unsigned_rejects``, ``bad_signature_rejects``,
    ``replay_rejects``. Lockstep: ``ticks_sent``, ``replies`` (answers accepted),
    ``stale_replies`` (not answering the current tick), ``duplicate_replies``,
    ``missing_replies`` (no answer in time: px4 policy held the last command; real time: the
    tick went unanswered), ``late_replies`` (real time: answered after the next tick was due),
    ``resent_ticks`` (strict lockstep: a tick's frames sent again after no reply came),
    ``sensors_answered``, ``duplicate_sensor``, ``stale_sensor``, ``skipped_sensor`` (real
    time: older frames passed over for the newest), ``repeated_answers`` (a repeated sensor
    frame answered again with the reply already computed). Latency [µs]: round trip
    from a sensor frame's send to the receipt of its answer.
    """

    frames_in: int
    bytes_in: int
    frames_out: int
    bytes_out: int
    send_failures: int
    crc_errors: int
    truncated_frames: int
    bad_flags: int
    unknown_msgid: int
    bytes_skipped: int
    decode_errors: int
    invalid_values: int
    seq_lost: int
    foreign_sysid: int
    unexpected_msgid: int
    unsigned_rejects: int
    bad_signature_rejects: int
    replay_rejects: int
    ticks_sent: int
    replies: int
    stale_replies: int
    duplicate_replies: int
    missing_replies: int
    late_replies: int
    resent_ticks: int
    sensors_answered: int
    duplicate_sensor: int
    stale_sensor: int
    skipped_sensor: int
    repeated_answers: int
    foreign_peer: int
    peer_connects: int
    peer_losses: int
    transport_drops: int
    latency_count: int
    latency_p50_us: float
    latency_p99_us: float
    latency_max_us: float
    latency_mean_us: float

    @property
    def parse_errors(self) -> int:
        """Candidate frames thrown away by the parser (CRC, truncation, flags, unknown id)."""
        return self.crc_errors + self.truncated_frames + self.bad_flags + self.unknown_msgid

    @property
    def signature_rejects(self) -> int:
        return self.unsigned_rejects + self.bad_signature_rejects + self.replay_rejects

    def as_dict(self) -> dict[str, float]:
        d: dict[str, float] = dataclasses.asdict(self)
        d["parse_errors"] = self.parse_errors
        d["signature_rejects"] = self.signature_rejects
        return d

    def format(self, name: str = "link") -> str:
        """A few human lines: traffic, errors, lockstep and latency (zero counts left out)."""
        lines = [
            f"{name}: in {self.frames_in} frames / {self.bytes_in} B, "
            f"out {self.frames_out} frames / {self.bytes_out} B"
        ]
        groups = (
            ("errors", ("send_failures", "crc_errors", "truncated_frames", "bad_flags",
                        "unknown_msgid", "bytes_skipped", "decode_errors", "invalid_values",
                        "seq_lost", "foreign_sysid", "foreign_peer", "unexpected_msgid",
                        "unsigned_rejects", "bad_signature_rejects", "replay_rejects",
                        "transport_drops")),
            ("peer", ("peer_connects", "peer_losses")),
            ("lockstep", ("ticks_sent", "replies", "stale_replies", "duplicate_replies",
                          "missing_replies", "late_replies", "resent_ticks",
                          "sensors_answered", "duplicate_sensor", "stale_sensor",
                          "skipped_sensor", "repeated_answers")),
        )  # fmt: skip
        for title, keys in groups:
            parts = [f"{k} {getattr(self, k)}" for k in keys if getattr(self, k)]
            lines.append(f"  {title}: " + (", ".join(parts) if parts else "none"))
        if self.latency_count:
            lines.append(
                f"  round trip: n {self.latency_count}, p50 {self.latency_p50_us:.1f} µs, "
                f"p99 {self.latency_p99_us:.1f} µs, max {self.latency_max_us:.1f} µs"
            )
        return "\n".join(lines)
