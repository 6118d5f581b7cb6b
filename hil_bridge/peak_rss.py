"""Peak resident memory of this process, for the end-of-run summaries of plant and vehicle.

Linux keeps a process's ``ru_maxrss`` (``getrusage``, or ``wait4`` of a child) as the larger
of its own peak and the peak of the address space it replaced at ``exec``: a child started
with ``vfork`` + ``exec`` (Python's ``subprocess``) reports its parent's peak when that is
larger, so a parent cannot learn its children's memory that way. ``VmHWM`` of
``/proc/self/status`` is the high-water mark of this process's own address space only; it is
read at the end of a run (after the logs are written). Elsewhere ``getrusage`` is used.
"""

from __future__ import annotations

import resource
import sys


def peak_rss_mb() -> float:
    """This process's peak resident set size [MiB] so far."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024.0 * 1024.0) if sys.platform == "darwin" else rss / 1024.0
