"""The paper's law, pure: quaternion math, estimator, trajectory generator, baseline, MRAC,
allocation, hedging, height hold, sequencer, events, design parameters, the parameter-table
type. Imports only ``controller.law`` and the link's typed records (``hil_bridge.records``):
no I/O, no clock, no PyBullet. ``firmware/law/*.c`` mirrors these modules by name."""
