"""The PyBullet world (``world``) and the simulator that steps it with the model, one tick at
a time (``simulator``). Imports ``plant.model``, ``plant.physics``, PyBullet and
``hil_bridge.records``: no link, no clock."""
