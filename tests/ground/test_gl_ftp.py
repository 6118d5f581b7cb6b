"""MAVLink FTP: the parameter file in one transfer, everything else NAKed at once."""

from __future__ import annotations

import struct

import pytest
from pymavlink.dialects.v20 import common as mav
from pymavlink.mavftp import MAVFTP

from controller.law.param_table import ParamSpec, ParamTable
from controller.vehicle import ground_link_ftp as ftp

HDR = struct.Struct("<HBBBBBBI")


def _request(seq: int, opcode: int, data: bytes = b"", *, size: int | None = None,
             offset: int = 0, session: int = 0):
    payload = HDR.pack(seq, session, opcode, len(data) if size is None else size, 0, 0, 0,
                       offset) + data
    payload += b"\0" * (251 - len(payload))
    return mav.MAVLink_file_transfer_protocol_message(0, 1, 1, payload)


def _ops(msgs):
    out = []
    for m in msgs:
        if m.get_type() == "FILE_TRANSFER_PROTOCOL":
            p = bytes(m.payload)
            seq, _session, opcode, size, req, burst, _pad, offset = HDR.unpack_from(p)
            out.append((seq, opcode, req, burst, offset, p[12:12 + size]))
    return out


def _download(rig, path: str) -> tuple[bytes, int]:
    opened = _ops(rig.exchange(_request(10, ftp.OP_OPEN_FILE_RO, path.encode()), 0.002))
    assert len(opened) == 1 and opened[0][1] == ftp.OP_ACK, opened
    size = struct.unpack("<I", opened[0][5])[0]
    replies = _ops(rig.exchange(_request(11, ftp.OP_BURST_READ_FILE, size=239), 0.002))
    data = b"".join(r[5] for r in replies if r[1] == ftp.OP_ACK)
    assert replies[-1][3] == 1  # burst complete on the last packet
    assert [r[0] for r in replies] == list(range(12, 12 + len(replies)))  # seq = request + 1..
    return data, size


def test_param_file_is_one_transfer_with_every_parameter(rig):
    # GIVEN a vehicle whose parameter table has floats and ints, one changed from its default
    rig.vehicle.params.set("PULSE_COUNT", 7)
    # WHEN MAVProxy's request (@PARAM/param.pck?withdefaults=1) is opened and burst-read
    data, size = _download(rig, "@PARAM/param.pck?withdefaults=1")
    # THEN the file is complete and pymavlink's decoder reads every parameter and default
    assert len(data) == size
    pdata = MAVFTP.ftp_param_decode(data)
    got = {name.decode(): value for name, value, _t in pdata.params}
    table = rig.vehicle.params
    assert set(got) == {s.name for s in table}
    for spec in table:
        assert got[spec.name] == pytest.approx(table.get(spec.name), rel=1e-6)
    defaults = {name.decode(): value for name, value, _t in pdata.defaults}
    assert defaults["PULSE_COUNT"] == 4 and got["PULSE_COUNT"] == 7


def test_param_file_decodes_with_mavproxys_reader_too(rig):
    from MAVProxy.modules.lib.param_ftp import ftp_param_decode

    data, _ = _download(rig, "@PARAM/param.pck")
    pdata = ftp_param_decode(data)
    assert pdata is not None and pdata.defaults is None
    assert len(pdata.params) == len(rig.vehicle.params)


def test_past_the_end_a_read_is_nacked_end_of_file(rig):
    data, size = _download(rig, "@PARAM/param.pck")
    out = _ops(rig.exchange(_request(20, ftp.OP_BURST_READ_FILE, size=239, offset=size), 0.002))
    assert [(r[1], r[5]) for r in out] == [(ftp.OP_NAK, bytes([ftp.ERR_EOF]))]
    out = _ops(rig.exchange(_request(21, ftp.OP_READ_FILE, size=100, offset=0), 0.002))
    assert out[0][1] == ftp.OP_ACK and out[0][5] == data[:100]


@pytest.mark.parametrize("path", [
    "/general.json",  # QGroundControl's component metadata (PX4 serves it)
    "mftp://etc/extras/component_general.json.xz",
    "@PARAM/nonexistent.pck",
])
def test_files_not_served_are_nacked_in_the_same_service_call(rig, path):
    # GIVEN a request for a file the vehicle does not have
    # WHEN it is handled (one service call, 1 ms of the loop)
    out = _ops(rig.exchange(_request(5, ftp.OP_OPEN_FILE_RO, path.encode()), 0.001))
    # THEN it is NAKed with "file not found" at once
    assert [(r[1], r[2], r[5]) for r in out] == [
        (ftp.OP_NAK, ftp.OP_OPEN_FILE_RO, bytes([ftp.ERR_FILE_NOT_FOUND]))]


@pytest.mark.parametrize("opcode", [3, 6, 7, 8, 9, 99])
def test_writes_listings_and_unknown_opcodes_are_nacked(rig, opcode):
    out = _ops(rig.exchange(_request(5, opcode, b"/x"), 0.001))
    assert len(out) == 1 and out[0][1] == ftp.OP_NAK


def test_the_session_is_the_one_the_open_carried(rig):
    # GIVEN MAVProxy's way: the client picks the session id (201) in its OpenFileRO
    opened = _ops(rig.exchange(_request(1, ftp.OP_OPEN_FILE_RO, PARAM, session=201), 0.002))
    assert opened[0][1] == ftp.OP_ACK
    # THEN reads in that session are served, reads in another are NAKed
    ok = _ops(rig.exchange(_request(2, ftp.OP_READ_FILE, size=10, session=201), 0.002))
    bad = _ops(rig.exchange(_request(3, ftp.OP_READ_FILE, size=10, session=7), 0.002))
    assert ok[0][1] == ftp.OP_ACK and bad[0][1] == ftp.OP_NAK
    # AND a second download in another session leaves the first one open (MAVProxy does that)
    rig.exchange(_request(4, ftp.OP_OPEN_FILE_RO, PARAM, session=202), 0.002)
    again = _ops(rig.exchange(_request(5, ftp.OP_READ_FILE, size=10, session=201), 0.002))
    assert again[0][1] == ftp.OP_ACK and again[0][5] == ok[0][5]


PARAM = b"@PARAM/param.pck?withdefaults=1"


def test_read_without_an_open_session_is_nacked(rig):
    out = _ops(rig.exchange(_request(5, ftp.OP_BURST_READ_FILE, size=239), 0.001))
    assert [(r[1], r[5]) for r in out] == [(ftp.OP_NAK, bytes([ftp.ERR_INVALID_SESSION]))]


def test_packed_names_share_prefixes_and_keep_int_and_float_types():
    table = ParamTable((
        ParamSpec("ATT_KQ", 1.5, 0.0, 10.0, "1", "a"),
        ParamSpec("ATT_KW", 0.25, 0.0, 10.0, "1", "b"),
        ParamSpec("ADAPTIVE", 1, 0, 1, "bool", "c", kind="int"),
    ))
    data = ftp.pack_params(table, with_defaults=False)
    pdata = MAVFTP.ftp_param_decode(data)
    assert [(n.decode(), v) for n, v, _t in pdata.params] == [
        ("ADAPTIVE", 1), ("ATT_KQ", 1.5), ("ATT_KW", 0.25)]
    # ATT_KW after ATT_KQ: 5 characters shared, one new
    assert data.count(b"ATT_K") == 1
