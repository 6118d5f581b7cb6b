"""The plant's pure model: parameters, the one frame-conversion module, rotors, sensors (IMU,
baro, mag, GPS, noise), battery, payload geometry, events, setup. Imports only
``plant.model`` and ``hil_bridge.records``: no I/O, no clock, no PyBullet."""
