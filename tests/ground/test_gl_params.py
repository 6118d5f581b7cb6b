"""The parameter protocol over the core's ParamTable: list, read, set, refusals, encoding."""

from __future__ import annotations

import math
import struct

import pytest
from ground_fakes import SPECS
from pymavlink.dialects.v20 import common as mav

from controller.vehicle.ground_link_params import int_to_wire, wire_to_int

REAL32, INT32 = mav.MAV_PARAM_TYPE_REAL32, mav.MAV_PARAM_TYPE_INT32


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def values(msgs) -> list:
    return [m for m in msgs if m.get_type() == "PARAM_VALUE"]


def set_msg(name: str, value: float, ptype: int):
    return mav.MAVLink_param_set_message(1, 1, name.encode(), value, ptype)


def test_request_list_sends_every_parameter_once_with_count_and_index(rig):
    # GIVEN a table of len(SPECS) parameters
    out = rig.exchange(mav.MAVLink_param_request_list_message(1, 1), seconds=0.02)
    pv = values(out)
    # THEN one PARAM_VALUE per parameter, indices 0..N-1 in table order, count N
    assert [p.param_index for p in pv] == list(range(len(SPECS)))
    assert [p.param_id for p in pv] == [s.name for s in SPECS]
    assert {p.param_count for p in pv} == {len(SPECS)}


def test_request_list_is_spread_over_service_calls(rig_factory):
    # GIVEN at most 2 PARAM_VALUEs per service() call
    rig = rig_factory(params_per_service=2)
    rig.gcs.send(mav.MAVLink_param_request_list_message(1, 1))
    # WHEN one service() call runs
    rig.now_s += 1e-3
    rig.gl.service(rig.now_s)
    # THEN only 2 went out; the rest follow on later calls
    assert len(values(rig.gcs.poll())) == 2
    assert len(values(rig.run(0.01))) == len(SPECS) - 2


def test_int_parameters_travel_bytewise_and_floats_as_real32(rig):
    # GIVEN PULSE_COUNT = 4 (int) and ATT_P_ROLL = 6.5 (float)
    pv = {
        p.param_id: p
        for p in values(rig.exchange(mav.MAVLink_param_request_list_message(1, 1), seconds=0.02))
    }
    # THEN the int's float carries the bit pattern of int32 4 (5.6e-45), type INT32
    assert pv["PULSE_COUNT"].param_type == INT32
    assert struct.pack("<f", pv["PULSE_COUNT"].param_value) == struct.pack("<i", 4)
    assert (pv["ATT_P_ROLL"].param_type, pv["ATT_P_ROLL"].param_value) == (REAL32, 6.5)


def test_read_by_name_and_by_index(rig):
    # GIVEN the table
    by_name = values(rig.exchange(mav.MAVLink_param_request_read_message(1, 1, b"MRAC_GAMMA", -1)))
    by_index = values(rig.exchange(mav.MAVLink_param_request_read_message(1, 1, b"", 1)))
    # THEN by name gives MRAC_GAMMA at its index; by index 1 gives RATE_P_ROLL
    assert [(p.param_id, p.param_index, p.param_value) for p in by_name] == [("MRAC_GAMMA", 2, 0.5)]
    assert [p.param_id for p in by_index] == ["RATE_P_ROLL"]


def test_an_unknown_name_is_not_answered(rig):
    # GIVEN a read of a name the table lacks
    out = rig.exchange(mav.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1))
    # THEN no PARAM_VALUE (as PX4: the client times out) and it is counted
    assert values(out) == [] and rig.gl.counters.params_unknown == 1


def test_an_accepted_set_is_stored_signalled_and_echoed_to_every_link(rig):
    # GIVEN ATT_P_ROLL = 6.5
    out = rig.exchange(set_msg("ATT_P_ROLL", 7.25, REAL32))
    rig.gcs2.poll()
    # THEN the table holds 7.25, the core was told, both links got the new value
    assert rig.vehicle.params.get("ATT_P_ROLL") == 7.25
    assert rig.vehicle.count("params_changed") == 1
    for msgs in (out, rig.gcs2.inbox):
        assert [(p.param_id, p.param_value) for p in values(msgs)] == [("ATT_P_ROLL", 7.25)]


def test_a_bytewise_int_set_is_decoded(rig):
    # GIVEN MAVSDK's set_param_int("PULSE_COUNT", 12): the float with int32 12's bits
    out = rig.exchange(set_msg("PULSE_COUNT", int_to_wire(12), INT32))
    # THEN 12 is stored and echoed the same way
    assert rig.vehicle.params.get("PULSE_COUNT") == 12
    assert wire_to_int(values(out)[0].param_value) == 12


def test_an_out_of_range_set_is_refused_and_the_old_value_echoed(rig):
    # GIVEN ATT_P_ROLL = 6.5 with range [0, 40]
    out = rig.exchange(set_msg("ATT_P_ROLL", 1000.0, REAL32))
    # THEN the table keeps 6.5, the echo says 6.5, a STATUSTEXT names value and range
    assert rig.vehicle.params.get("ATT_P_ROLL") == 6.5
    assert [p.param_value for p in values(out)] == [6.5]
    assert rig.vehicle.count("params_changed") == 0
    texts = rig.gcs.statustexts(out)
    assert any("1000" in t and "[0, 40]" in t for t in texts), texts


def test_a_set_with_the_wrong_type_is_refused(rig):
    # GIVEN an int parameter set with param_type REAL32 (a cast, not byte-wise, client)
    out = rig.exchange(set_msg("PULSE_COUNT", 12.0, REAL32))
    # THEN refused: old value 4 echoed as INT32
    assert rig.vehicle.params.get("PULSE_COUNT") == 4
    assert [(wire_to_int(p.param_value), p.param_type) for p in values(out)] == [(4, INT32)]


def test_a_nan_set_is_refused(rig):
    # GIVEN a float parameter set to NaN
    rig.exchange(set_msg("MRAC_GAMMA", math.nan, REAL32))
    # THEN the value is unchanged and the refusal counted
    assert rig.vehicle.params.get("MRAC_GAMMA") == 0.5
    assert rig.gl.counters.params_rejected == 1


def test_float32_values_round_trip_exactly(rig):
    # GIVEN a value that float32 cannot hold exactly (0.15)
    out = rig.exchange(set_msg("RATE_P_ROLL", 0.15, REAL32))
    # THEN the stored value is the float32 value sent, and the echo has the same bits
    assert rig.vehicle.params.get("RATE_P_ROLL") == f32(0.15)
    assert values(out)[0].param_value == f32(0.15)


@pytest.mark.parametrize("value", [0, 1, 4, 4001, -1, -123456, 2**31 - 1 - 2**24, -(2**31)])
def test_bytewise_int_encoding_round_trips(value):
    # GIVEN an int32 (outside the float32 NaN patterns)
    # WHEN encoded to the wire float and decoded
    # THEN it comes back, and the float's bits are the int's bits
    raw = int_to_wire(value)
    assert wire_to_int(raw) == value
    assert struct.pack("<f", raw) == struct.pack("<i", value)


def test_bytewise_decoding_of_narrow_int_types_uses_the_low_bytes():
    # GIVEN an INT8 -3 and a UINT16 40000 packed byte-wise in the float's low bytes
    raw8 = struct.unpack("<f", struct.pack("<bxxx", -3))[0]
    raw16 = struct.unpack("<f", struct.pack("<Hxx", 40000))[0]
    # THEN they decode to -3 and 40000
    assert wire_to_int(raw8, mav.MAV_PARAM_TYPE_INT8) == -3
    assert wire_to_int(raw16, mav.MAV_PARAM_TYPE_UINT16) == 40000
