"""The onboard mission sequencer: controller events at exact ticks of mission time.

Events (``controller.law.events``) carry mission time in integer µs (architecture §2: since the
flight start, the first tick flown armed) and run on the first tick whose mission time is
>= their ``t_us``, so a lockstep mission is deterministic whatever the machine's speed:

* AttitudeStep: the reference attitude becomes the ZYX Euler angles given (ends a pulse train);
* RollPulses: pulse k (0-based) is on during [t + k (w + g), t + k (w + g) + w) at
  ±amplitude about the roll set point in force when the train starts (sign alternating from +
  when ``alternate``); between and after the pulses the roll returns to that set point;
* HeightStep: the height set point;
* AdaptationSwitch: reported to the flight core, which switches the MRAC.

The sequencer only holds set points (Euler angles in rad, height in m); the flight core turns
them into q_r and runs the generator. ``pop_reached`` gives the indices of the items run since
the last call (for MISSION_ITEM_REACHED).
"""

from __future__ import annotations

from collections.abc import Sequence

from controller.law.events import (
    AdaptationSwitch,
    AttitudeStep,
    ControllerEvent,
    HeightStep,
    RollPulses,
)


class Sequencer:
    """Mission items and the set points they produce."""

    def __init__(self) -> None:
        self.items: tuple[ControllerEvent, ...] = ()
        self.current = 0
        self._reached: list[int] = []
        self.roll_rad = 0.0
        self.pitch_rad = 0.0
        self.yaw_rad = 0.0
        self.height_sp_m: float | None = None
        self._train: RollPulses | None = None
        self._train_base = 0.0
        self._pulse_offset = 0.0
        self.version = 0  # increases whenever the reference attitude changes

    # -- mission management --------------------------------------------------------------
    def load(self, events: Sequence[ControllerEvent]) -> None:
        """Replace the mission (items keep their upload order; times must not decrease)."""
        items = tuple(events)
        for i in range(1, len(items)):
            if items[i].t_us < items[i - 1].t_us:
                raise ValueError(
                    f"mission item {i} at {items[i].t_us} µs comes before item {i - 1} at "
                    f"{items[i - 1].t_us} µs: items must be in time order"
                )
        for i, ev in enumerate(items):
            if not isinstance(ev, AttitudeStep | RollPulses | AdaptationSwitch | HeightStep):
                raise ValueError(f"mission item {i}: not a controller event: {ev!r}")
        self.items = items
        self.current = 0
        self._reached.clear()

    def clear(self) -> None:
        self.load(())
        self.stop_pulses()

    def set_current(self, seq: int) -> None:
        if not 0 <= seq <= len(self.items):
            raise ValueError(f"mission item {seq} out of range 0..{len(self.items)}")
        self.current = seq

    def pop_reached(self) -> list[int]:
        out = self._reached[:]
        self._reached.clear()
        return out

    @property
    def done(self) -> bool:
        return self.current >= len(self.items) and self._train is None

    # -- set points ----------------------------------------------------------------------
    def hold(self, roll_rad: float, pitch_rad: float, yaw_rad: float,
             height_sp_m: float | None) -> None:
        """Set the set points directly (arming, mode changes); ends any pulse train."""
        self.stop_pulses()
        self.roll_rad, self.pitch_rad, self.yaw_rad = roll_rad, pitch_rad, yaw_rad
        self.height_sp_m = height_sp_m
        self.version += 1

    def stop_pulses(self) -> None:
        if self._train is not None or self._pulse_offset:
            self._train = None
            self._pulse_offset = 0.0
            self.roll_rad = self._train_base
            self.version += 1

    @property
    def roll_ref_rad(self) -> float:
        """The reference roll including the pulse in progress."""
        return self.roll_rad + self._pulse_offset

    def step(self, mission_t_us: int) -> list[ControllerEvent]:
        """Run the items due at ``mission_t_us`` and the pulse edges; return the items run
        (the flight core acts on AdaptationSwitch)."""
        ran: list[ControllerEvent] = []
        items = self.items
        while self.current < len(items) and items[self.current].t_us <= mission_t_us:
            ev = items[self.current]
            self._reached.append(self.current)
            self.current += 1
            ran.append(ev)
            if isinstance(ev, AttitudeStep):
                self.stop_pulses()
                self.roll_rad, self.pitch_rad, self.yaw_rad = ev.roll_rad, ev.pitch_rad, ev.yaw_rad
                self.version += 1
            elif isinstance(ev, RollPulses):
                self.stop_pulses()
                self._train = ev
                self._train_base = self.roll_rad
            elif isinstance(ev, HeightStep):
                self.height_sp_m = ev.height_m
        train = self._train
        if train is not None:
            offset = 0.0
            dt = mission_t_us - train.t_us
            period = train.width_us + train.gap_us
            k = dt // period if period > 0 else 0
            if dt >= (train.count - 1) * period + train.width_us:
                self._train = None  # the last pulse has ended
            elif dt - k * period < train.width_us:
                sign = -1.0 if (train.alternate and k % 2) else 1.0
                offset = sign * train.amplitude_rad
            if offset != self._pulse_offset:
                self._pulse_offset = offset
                self.version += 1
            if self._train is None:
                self.roll_rad = self._train_base
        return ran
