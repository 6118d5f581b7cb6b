"""When strict lockstep sends a tick again: a retransmission timer after TCP's (RFC 6298).

A fixed resend interval floods a slow peer: an emulated board that takes 100 ms of wall time
per tick got each tick's frames about 250 times at 10 ms, answered every copy, and fell to
0.0004× real time. So the first resend waits the retransmission timeout

    RTO = max(min_s, SRTT + 4 RTTVAR),   capped at max_s,

from the smoothed round trip of the ticks answered without a resend (Karn's rule: a tick
that was re-sent says nothing about the round trip), and each further resend of the same
tick waits twice as long as the one before (capped at ``max_s``); a tick answered only after
resends leaves the timeout at the wait that got the answer, so the next tick is not re-sent
early again (RFC 6298 §5.7) and, answered without a resend, gives the round trip a sample.
Per tick answered without a resend:

    first sample R:  SRTT = R, RTTVAR = R / 2
    then:            RTTVAR = 3/4 RTTVAR + 1/4 |SRTT − R|,  SRTT = 7/8 SRTT + 1/8 R

Pure arithmetic on the round trips it is handed [s]; no clock of its own.
"""

from __future__ import annotations


class ResendTimer:
    """Retransmission timeout of one link [s].

    min_s : the shortest wait before a resend (a lost datagram on a fast link).
    max_s : the longest wait between two sends of one tick.
    """

    __slots__ = ("max_s", "min_s", "rto_s", "rttvar_s", "srtt_s")

    def __init__(self, min_s: float = 0.01, max_s: float = 0.5):
        if not 0.0 < min_s <= max_s:
            raise ValueError(f"resend timer: need 0 < min_s <= max_s, got {min_s}, {max_s}")
        self.min_s = min_s
        self.max_s = max_s
        self.srtt_s: float | None = None
        self.rttvar_s = 0.0
        self.rto_s = min_s

    def answered(self, rtt_s: float) -> None:
        """A tick answered without a resend after ``rtt_s``: update SRTT, RTTVAR and RTO."""
        srtt = self.srtt_s
        if srtt is None:
            srtt = rtt_s
            var = 0.5 * rtt_s
        else:
            d = srtt - rtt_s
            var = 0.75 * self.rttvar_s + 0.25 * (d if d >= 0.0 else -d)
            srtt = 0.875 * srtt + 0.125 * rtt_s
        self.srtt_s = srtt
        self.rttvar_s = var
        rto = srtt + 4.0 * var
        self.rto_s = self.min_s if rto < self.min_s else (self.max_s if rto > self.max_s else rto)

    def answered_after_resends(self, wait_s: float) -> None:
        """A tick answered only after resends, the last wait ``wait_s``: keep that timeout."""
        if wait_s > self.rto_s:
            self.rto_s = self.max_s if wait_s > self.max_s else wait_s

    def backoff(self, wait_s: float) -> float:
        """The wait after a resend that followed a wait of ``wait_s``: twice it, capped."""
        w = 2.0 * wait_s
        return self.max_s if w > self.max_s else w
