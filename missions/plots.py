"""The paper's figures for one flight (DESIGN §7 ``plots/*.png``).

* ``attitude.png`` — Fig. 4 / Fig. 6: roll and pitch, reference q_r (grey), trajectory
  generator q_c (red), actual (blue); adaptation switches as dashed red lines, payload events
  as dotted black lines.
* ``roll_closeup.png`` — Fig. 5 / Fig. 7: the roll angle over a pulse pair, one panel without
  and one with the adaptation when the flight has both.
* ``adaptive_estimates.png`` — Θ̂, Λ̂ (relative to its design value) and τ̂_d.
* ``tracking_error.png`` — geodesic error against q_c and q_r.
* ``rotors.png`` — rotor speeds and ESC commands.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from missions.attitude_arrays import angle_between_deg
from missions.metrics import Telemetry
from missions.plot_names import FIGURE_NAMES

REF, CMD, ACT = "0.6", "tab:red", "tab:blue"


def _save(fig, path: Path) -> bool:
    """Write the figure as PNG (zlib level 1: the same pixels, a third of the encoding time,
    files about 30 % larger) and free it."""
    fig.savefig(path, dpi=110, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    return True


def _layout(fig, title: bool = True, xlabel: bool = True) -> None:
    """Fixed margins in inches (what ``tight_layout`` finds for these figures, without the
    extra text-layout pass it costs: about a third of each figure's drawing time)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(
        left=1.05 / w, right=1.0 - 0.2 / w,
        bottom=(0.55 if xlabel else 0.3) / h, top=1.0 - (0.4 if title else 0.15) / h,
        wspace=0.22, hspace=0.25,
    )


def _marks(ax, mission: Any) -> None:
    from controller.law.events import AdaptationSwitch
    from plant.model.events import AttachPayload, DetachPayload

    for ev in mission.controller_events:
        if isinstance(ev, AdaptationSwitch):
            ax.axvline(ev.t_us * 1e-6, color=CMD, ls="--", lw=1.0)
    for ev in mission.plant_events:
        if isinstance(ev, AttachPayload | DetachPayload):
            ax.axvline(ev.t_us * 1e-6, color="k", ls=":", lw=1.0)


def _attitude(tel: Telemetry, mission: Any, path: Path) -> bool:
    t = tel.t_s
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax, axis in zip(axes, ("roll", "pitch")):
        ax.plot(t, tel.column(f"ref_{axis}_deg"), color=REF, lw=1.0, label="reference q_r")
        ax.plot(t, tel.column(f"cmd_{axis}_deg"), color=CMD, lw=1.0, label="command q_c")
        ax.plot(t, tel.column(f"true_{axis}_deg"), color=ACT, lw=1.0, label="actual")
        _marks(ax, mission)
        ax.set_ylabel(f"{axis} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"{mission.name}: attitude (dashed red: adaptation switch, dotted: payload)")
    axes[-1].set_xlabel("mission time [s]")
    _layout(fig)
    return _save(fig, path)


def _closeup_windows(tel: Telemetry, mission: Any) -> list[tuple[str, float, float]]:
    from controller.law.events import RollPulses

    adaptive = tel.column("adaptive") if "adaptive" in tel else np.zeros(tel.n)
    windows: dict[str, tuple[float, float]] = {}
    for ev in mission.controller_events:
        if not isinstance(ev, RollPulses):
            continue
        period = (ev.width_us + ev.gap_us) * 1e-6
        t0 = ev.t_us * 1e-6
        # two subsequent pulses of different sign (the paper's Fig. 5): pulses 1 and 2 when
        # the train has them (pulse 0 follows the switch-on transient least cleanly)
        k0 = 1 if ev.count >= 3 else 0
        start = t0 + k0 * period - 0.15
        pulses = min(ev.count - k0, 2)
        stop = (
            start + 0.15 + (pulses - 1) * period + ev.width_us * 1e-6 + min(0.6, ev.gap_us * 1e-6)
        )
        i = min(int(np.searchsorted(tel.t_s, start + 0.15)), tel.n - 1)
        label = "with adaptation" if adaptive[i] else "baseline"
        windows.setdefault(label, (start, stop))
    return [(k, *v) for k, v in windows.items()]


def _closeup(tel: Telemetry, mission: Any, path: Path) -> bool:
    windows = _closeup_windows(tel, mission)
    if not windows:
        return False
    fig, axes = plt.subplots(1, len(windows), figsize=(6 * len(windows), 4), squeeze=False)
    t = tel.t_s
    for ax, (label, t0, t1) in zip(axes[0], windows):
        sl = (t >= t0) & (t <= t1)
        ax.plot(t[sl], tel.column("ref_roll_deg")[sl], color=REF, lw=1.2, label="reference")
        ax.plot(t[sl], tel.column("cmd_roll_deg")[sl], color=CMD, lw=1.2, label="command q_c")
        ax.plot(t[sl], tel.column("true_roll_deg")[sl], color=ACT, lw=1.2, label="actual")
        ax.set_title(f"roll, {label}")
        ax.set_xlabel("mission time [s]")
        ax.set_ylabel("roll [deg]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(loc="best", fontsize=8)
    _layout(fig)
    return _save(fig, path)


def estimate_panels(tel: Telemetry, mission: Any) -> list[tuple[str, list[np.ndarray]]]:
    """The three panels of ``adaptive_estimates.png``: (axis label, [component 1, 2, 3]):
    Θ̂ [1]; Λ̂ divided by the mission's design value Λ_D = J_D⁻¹ (``[design]``), so 1 is "as
    designed" and the true J_D/J shows where it settles; τ̂_d [rad/s²]."""
    lambda_d = mission.vehicle_setup().design.lambda_D
    return [
        ("Θ̂ (gyroscopic parameters) [1]", [tel.column(f"theta{i}_hat") for i in (1, 2, 3)]),
        ("Λ̂ / Λ_D (control effectiveness) [1]",
         [tel.column(f"lambda{i}_hat") / lambda_d[i - 1] for i in (1, 2, 3)]),
        ("τ̂_d (disturbance) [rad/s²]", [tel.column(f"taud{i}_hat") for i in (1, 2, 3)]),
    ]


def _estimates(tel: Telemetry, mission: Any, path: Path) -> bool:
    names = [f"{p}{i}_hat" for p in ("theta", "lambda", "taud") for i in (1, 2, 3)]
    if not all(n in tel for n in names):
        return False
    t = tel.t_s
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    panels = estimate_panels(tel, mission)
    for ax, prefix, (title, ys) in zip(axes, ("theta", "lambda", "taud"), panels):
        for i, color, y in zip((1, 2, 3), ("tab:blue", "tab:orange", "tab:green"), ys):
            ax.plot(t, y, color=color, lw=1.0, label=f"{prefix}{i}")
        _marks(ax, mission)
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("mission time [s]")
    axes[0].set_title(f"{mission.name}: adaptive estimates")
    _layout(fig)
    return _save(fig, path)


def _errors(tel: Telemetry, mission: Any, path: Path) -> bool:
    t = tel.t_s
    true_q = tel.quat("true_")
    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.plot(t, angle_between_deg(true_q, tel.quat("ref_")), color=REF, lw=1.0, label="‖q⁻¹ q_r‖")
    ax.plot(t, angle_between_deg(true_q, tel.quat("cmd_")), color=CMD, lw=1.0, label="‖q⁻¹ q_c‖")
    _marks(ax, mission)
    ax.set_ylabel("attitude error [deg]")
    ax.set_xlabel("mission time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    _layout(fig, title=False)
    return _save(fig, path)


def _rotors(tel: Telemetry, mission: Any, path: Path) -> bool:
    if not all(f"rotor{i}_rad_s" in tel for i in range(1, 5)):
        return False
    t = tel.t_s
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for i in range(1, 5):
        axes[0].plot(t, tel.column(f"rotor{i}_rad_s"), lw=0.8, label=f"rotor {i}")
        axes[1].plot(t, tel.column(f"u{i}"), lw=0.8, label=f"u{i}")
    axes[0].set_ylabel("rotor speed [rad/s]")
    axes[1].set_ylabel("ESC command u [1]")
    axes[1].set_xlabel("mission time [s]")
    for ax in axes:
        _marks(ax, mission)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=4)
    _layout(fig, title=False)
    return _save(fig, path)


# each figure (``missions.plot_names.FIGURE_NAMES``, in its order) and the function that
# draws it (False: the flight has no data for it)
_DRAW = {
    "attitude.png": _attitude,
    "roll_closeup.png": _closeup,
    "adaptive_estimates.png": _estimates,
    "tracking_error.png": _errors,
    "rotors.png": _rotors,
}
_FIGURES = tuple((name, _DRAW[name]) for name in FIGURE_NAMES)


def write_plots(
    tel: Telemetry, mission: Any, folder: str | Path, names: tuple[str, ...] | None = None
) -> list[Path]:
    """Write the figures ``names`` (None: every one, ``FIGURE_NAMES``) of one flight into
    ``folder``; returns the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    unknown = set(names or ()) - set(FIGURE_NAMES)
    if unknown:
        raise ValueError(f"no figure {sorted(unknown)}; the figures: {', '.join(FIGURE_NAMES)}")
    return [
        folder / name
        for name, draw in _FIGURES
        if (names is None or name in names) and draw(tel, mission, folder / name)
    ]
