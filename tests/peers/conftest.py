"""The peer-law tests reuse the flight harness of tests/controller (``ctl_harness``)."""

from __future__ import annotations

import sys
from pathlib import Path

_CTL = str(Path(__file__).resolve().parents[1] / "controller")
if _CTL not in sys.path:
    sys.path.append(_CTL)
