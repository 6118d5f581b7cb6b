"""In-memory transport pair: the very same MAVLink bytes, no socket.

``memory_pair()`` returns two connected ends. Each ``send`` is delivered whole to the other
end's ``recv`` (datagram semantics), in order. One thread may drive both ends: ``recv(0)``
returns at once. Two threads may also use the two ends: ``recv(timeout_s > 0)`` then waits
on a condition that ``send`` notifies only when the other side is waiting, so the
single-threaded path takes no lock.

A queue holds at most ``capacity`` messages; more are dropped and counted (``dropped`` of
the sending end), like a full socket buffer. Closing one end makes the other see its peer
lost (``peer_losses``, ``on_peer_lost``); its sends are then dropped and counted.
"""

from __future__ import annotations

import threading
import time
from collections import deque

from hil_bridge.transport import TransportBase, TransportError


class MemoryTransport(TransportBase):
    """One end of an in-memory pair (make them with ``memory_pair``)."""

    is_datagram = True

    def __init__(self, name: str, capacity: int):
        super().__init__(f"memory:{name}")
        self._inbox: deque[bytes] = deque()
        self._capacity = capacity
        self._cond = threading.Condition(threading.Lock())
        self._waiting = False
        self._other: MemoryTransport | None = None

    def send(self, data: bytes) -> bool:
        if self.closed:
            raise TransportError(f"{self.url}: send after close")
        other = self._other
        if other is None or other.closed:
            self.dropped += 1
            return False
        box = other._inbox
        if len(box) >= other._capacity:
            self.dropped += 1
            return False
        box.append(data)
        if other._waiting:
            with other._cond:
                other._cond.notify()
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        box = self._inbox
        if box:
            return box.popleft()
        if self.closed:
            raise TransportError(f"{self.url}: recv after close")
        if timeout_s <= 0:
            return None
        deadline = time.monotonic() + timeout_s
        with self._cond:
            self._waiting = True
            try:
                while not box:
                    left = deadline - time.monotonic()
                    if left <= 0 or self.closed:
                        return None
                    self._cond.wait(left)
            finally:
                self._waiting = False
        return box.popleft()

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        other = self._other
        if other is not None:
            other._peer_down()
            with other._cond:
                other._cond.notify_all()
        self._peer_down()


def memory_pair(
    name: str = "hil", capacity: int = 65536
) -> tuple[MemoryTransport, MemoryTransport]:
    """Two connected in-memory ends (``a`` for the simulator, ``b`` for the vehicle, say)."""
    if capacity < 1:
        raise ValueError(f"capacity must be >= 1, got {capacity}")
    a = MemoryTransport(f"{name}/a", capacity)
    b = MemoryTransport(f"{name}/b", capacity)
    a._other = b
    b._other = a
    a._peer_up(b.url)
    b._peer_up(a.url)
    return a, b
