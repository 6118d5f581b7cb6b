"""Seeded standard-normal draws for the 1 kHz sensor models, pregenerated in blocks.

Drawing one normal at a time from ``numpy.random.Generator`` costs about a microsecond a
call; a block of ``block`` rows drawn at once and handed out as plain-float rows costs a few
tens of nanoseconds a row. The sequence depends only on the generator's seed and the row
width, never on timing, so a seeded run is bit-for-bit repeatable.
"""

from __future__ import annotations

import numpy as np


class NormalRows:
    """Rows of ``width`` independent N(0, 1) draws from ``rng``.

    rng : the injected, seeded generator (owned by this stream from now on).
    width : draws per row (one sensor sample).
    block : rows drawn per refill.
    """

    def __init__(self, rng: np.random.Generator, width: int, block: int = 1024):
        if width < 1 or block < 1:
            raise ValueError(f"NormalRows: width {width} and block {block} must be >= 1")
        self._rng = rng
        self._width = width
        self._block = block
        self._rows: list[list[float]] = []
        self._i = 0

    def next(self) -> list[float]:
        """The next row (a list of ``width`` floats)."""
        i = self._i
        rows = self._rows
        if i >= len(rows):
            rows = self._rows = self._rng.standard_normal((self._block, self._width)).tolist()
            i = 0
        self._i = i + 1
        return rows[i]
