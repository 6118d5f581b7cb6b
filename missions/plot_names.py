"""The figures of a run (``plots/*.png``), in the order a run lists them.

Kept apart from ``missions.plots`` (which imports matplotlib, about a second) so the runner
can order the plot workers' files without importing it.
"""

FIGURE_NAMES = (
    "attitude.png",
    "roll_closeup.png",
    "adaptive_estimates.png",
    "tracking_error.png",
    "rotors.png",
)
