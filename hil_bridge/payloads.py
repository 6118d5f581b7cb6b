"""The payloads of the four HIL messages: message ids and ``struct`` layouts in the wire order
of pymavlink's generated common dialect (fields sorted by type size; checked against the
dialect at import), full sizes. Encoded by ``hil_bridge.codec``, decoded by
``hil_bridge.decode``.

Pure module: no I/O, no clock.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

MSG_ID_HIL_ACTUATOR_CONTROLS = mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS  # 93
MSG_ID_HIL_SENSOR = mavlink.MAVLINK_MSG_ID_HIL_SENSOR  # 107
MSG_ID_HIL_GPS = mavlink.MAVLINK_MSG_ID_HIL_GPS  # 113
MSG_ID_HIL_STATE_QUATERNION = mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION  # 115

STANDARD_GRAVITY_M_S2 = 9.80665  # mG <-> m/s² (PX4 CONSTANTS_ONE_G)

# Payload layouts, in pymavlink's wire order (checked against the dialect below).
SENSOR = struct.Struct("<QfffffffffffffIB")
ACTUATOR = struct.Struct("<QQ16fB")
GPS = struct.Struct("<QiiiHHHhhhHBBBH")
TRUTH = struct.Struct("<Q4ffffiiihhhHHhhh")

for _struct, _cls in (
    (SENSOR, mavlink.MAVLink_hil_sensor_message),
    (ACTUATOR, mavlink.MAVLink_hil_actuator_controls_message),
    (GPS, mavlink.MAVLink_hil_gps_message),
    (TRUTH, mavlink.MAVLink_hil_state_quaternion_message),
):
    if _struct.format != _cls.unpacker.format:  # pragma: no cover - guards a dialect change
        raise ImportError(
            f"pymavlink's {_cls.msgname} layout {_cls.unpacker.format!r} differs from the "
            f"bridge's {_struct.format!r}: update hil_bridge.payloads"
        )

SENSOR_LEN = SENSOR.size
ACTUATOR_LEN = ACTUATOR.size
GPS_LEN = GPS.size
TRUTH_LEN = TRUTH.size
