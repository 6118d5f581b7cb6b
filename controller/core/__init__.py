"""The flight core: one tick of estimator -> generator -> law -> allocation -> hedging, the
full parameter table, the vehicle setup and the ``VehicleControl`` commands; ``c_law`` is the
C firmware's core through ctypes. Imports ``controller.law``, ``controller.peers``,
``controller.core`` and ``hil_bridge.records``: no link, no clock, no PyBullet."""
