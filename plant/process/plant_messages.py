"""The plant's own messages on the HIL link besides the HIL frames: its HEARTBEAT, the
battery's BATTERY_STATUS, and the answer to COMMAND_LONG (SET_MESSAGE_INTERVAL of
HIL_STATE_QUATERNION or HIL_GPS changes that stream's rate; anything else is unsupported).
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as mavlink

MAV_CMD_SET_MESSAGE_INTERVAL = 511
HEARTBEAT_PERIOD_US = 1_000_000
PLANT_HEARTBEAT = mavlink.MAVLink_heartbeat_message(
    mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
)


def battery_status(b) -> mavlink.MAVLink_battery_status_message:
    """BATTERY_STATUS of a ``plant.model.battery.BatteryState``: pack voltage in cell 1 [mV] (the
    other cells unknown), current [cA], charge used [mAh], remaining [%]."""
    return mavlink.MAVLink_battery_status_message(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767,
        [min(65534, round(b.voltage_V * 1000.0))] + [65535] * 9,
        min(32767, round(b.current_A * 100.0)), round(b.consumed_mAh), -1,
        round(b.soc * 100.0),
    )


def answer_command(sim: Any, msg: Any, intervals: dict[int, int]) -> Any:
    """The COMMAND_ACK of a COMMAND_LONG to the plant; an accepted SET_MESSAGE_INTERVAL sets
    ``sim``'s stream rate and is remembered in ``intervals`` (message id -> interval [µs])."""
    if msg.command == MAV_CMD_SET_MESSAGE_INTERVAL:
        msg_id, interval = int(msg.param1), int(msg.param2)
        ok = sim.set_stream_interval(msg_id, interval)
        if ok:
            intervals[msg_id] = interval
        result = mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_UNSUPPORTED
    else:
        result = mavlink.MAV_RESULT_UNSUPPORTED
    return mavlink.MAVLink_command_ack_message(
        msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
    )
