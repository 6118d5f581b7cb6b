"""HIL link: transports, MAVLink 2 framing and signing, typed HIL records, lockstep and
real-time pacing, counters, serial budget. Imports neither the plant nor the controller."""

import os as _os

# pymavlink's mavutil reads this at import time; MAVSDK and PX4 speak MAVLink 2.
_os.environ.setdefault("MAVLINK20", "1")
