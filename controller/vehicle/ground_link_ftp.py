"""MAVLink FTP (FILE_TRANSFER_PROTOCOL, 110): every request answered at once.

Served: ``@PARAM/param.pck`` (also with ``?withdefaults=1``), the whole parameter table in
ArduPilot's packed format, which MAVProxy's ``param fetch`` and Mission Planner ask for
first (so a parameter download is one transfer of a few hundred bytes); read by
OpenFileRO + BurstReadFile or ReadFile, closed by TerminateSession / ResetSessions.
Anything else is NAKed at once: a file we do not have (QGroundControl's component metadata,
``/fs/microsd/...``) with ERR_FileNotFound, a write, remove or directory operation with
ERR_UnknownCommand, so no client waits for a timeout.

Packed format (MAVProxy ``modules/lib/param_ftp.py``, ArduPilot ``AP_Param``): a header
``<HHH`` magic (0x671b; 0x671c when defaults are included), parameter count, total count;
then per parameter (names sorted, so each shares a prefix with the one before): one byte
type | flags << 4 (type 3 int32, 4 float; flag 1: a default value follows), one byte
(name length − 1) << 4 | length of the prefix shared with the previous name, the rest of
the name, the value (and its default when it differs from the value).

Request / reply payload (mavlink.io "File Transfer Protocol"): ``<HBBBBBBI`` seq, session,
opcode, size, req_opcode, burst_complete, padding, offset, then up to 239 data bytes; the
reply's seq is the request's + 1.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mav

OP_TERMINATE_SESSION = 1
OP_RESET_SESSIONS = 2
OP_LIST_DIRECTORY = 3
OP_OPEN_FILE_RO = 4
OP_READ_FILE = 5
OP_BURST_READ_FILE = 15
OP_ACK = 128
OP_NAK = 129
ERR_FAIL = 1
ERR_INVALID_SESSION = 4
ERR_EOF = 6
ERR_UNKNOWN_COMMAND = 7
ERR_FILE_NOT_FOUND = 10

PARAM_FILE = "@PARAM/param.pck"
MAGIC = 0x671B
MAGIC_DEFAULTS = 0x671C
MAX_DATA = 239
MAX_SESSIONS = 4
HEADER = struct.Struct("<HBBBBBBI")
_TYPE_INT32, _TYPE_FLOAT = 3, 4
_FILE_OPS = frozenset({6, 7, 8, 9, 10, 11, 12, 13, 14})  # create/write/remove/... : NAK


def pack_params(table, *, with_defaults: bool) -> bytes:
    """The parameter table in ArduPilot's packed format (see the module docstring)."""
    specs = sorted(table, key=lambda s: s.name)
    out = [struct.pack("<HHH", MAGIC_DEFAULTS if with_defaults else MAGIC, len(specs),
                       len(specs))]
    last = b""
    for spec in specs:
        name = spec.name.encode("ascii")
        if not 1 <= len(name) <= 16:
            raise ValueError(f"parameter name {spec.name!r}: 1..16 characters in param.pck")
        common = 0
        while common < min(len(name) - 1, len(last), 15) and name[common] == last[common]:
            common += 1
        value = table.get(spec.name)
        fmt, ptype = ("<i", _TYPE_INT32) if spec.kind == "int" else ("<f", _TYPE_FLOAT)
        has_default = with_defaults and value != spec.default
        out.append(bytes([ptype | (0x10 if has_default else 0),
                          (len(name) - common - 1) << 4 | common]))
        out.append(name[common:])
        cast = int if spec.kind == "int" else float
        out.append(struct.pack(fmt, cast(value)))
        if has_default:
            out.append(struct.pack(fmt, cast(spec.default)))
        last = name
    return b"".join(out)


class FtpServer:
    """The vehicle's FTP server on its GroundLink ``gl``: up to MAX_SESSIONS open files, each
    under the session id the client's OpenFileRO carried (PX4's clients send 0; MAVProxy
    picks its own and may run two downloads at once)."""

    def __init__(self, gl) -> None:
        self._gl = gl
        self._files: dict[int, bytes] = {}  # session id -> the open file (a snapshot)
        self.requests = 0
        self.naks = 0

    def on_message(self, link: int, msg, now_s: float) -> None:
        self.requests += 1
        data = bytes(msg.payload)
        if len(data) < HEADER.size:
            self._gl.c.unexpected += 1
            return
        seq, session, opcode, size, _req, _burst, _pad, offset = HEADER.unpack_from(data)
        body = data[HEADER.size : HEADER.size + size]
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        r = _Reply(self._gl, link, peer, seq, session, opcode)
        if opcode == OP_TERMINATE_SESSION:
            self._files.pop(session, None)
            r.ack()
        elif opcode == OP_RESET_SESSIONS:
            self._files.clear()
            r.ack()
        elif opcode == OP_OPEN_FILE_RO:
            self._open(r, body)
        elif opcode in (OP_READ_FILE, OP_BURST_READ_FILE):
            f = self._files.get(session)
            if f is None:
                self.naks += 1
                r.nak(ERR_INVALID_SESSION)
            elif opcode == OP_READ_FILE:
                self._read(r, f, offset, size)
            else:
                self._burst(r, f, offset, size)
        elif opcode == OP_LIST_DIRECTORY:
            self.naks += 1
            r.nak(ERR_FILE_NOT_FOUND)
        else:
            self.naks += 1
            r.nak(ERR_UNKNOWN_COMMAND if opcode not in _FILE_OPS else ERR_FILE_NOT_FOUND)

    def _open(self, r: _Reply, body: bytes) -> None:
        path = body.split(b"\0", 1)[0].decode("utf-8", errors="replace")
        name, _, query = path.partition("?")
        if name != PARAM_FILE:
            self.naks += 1
            r.nak(ERR_FILE_NOT_FOUND)
            return
        with_defaults = "withdefaults=1" in query.split("&")
        f = pack_params(self._gl.vehicle.params, with_defaults=with_defaults)
        self._files.pop(r.session, None)
        while len(self._files) >= MAX_SESSIONS:  # the oldest session gives way
            del self._files[next(iter(self._files))]
        self._files[r.session] = f
        r.ack(struct.pack("<I", len(f)))

    def _read(self, r: _Reply, f: bytes, offset: int, size: int) -> None:
        if offset >= len(f):
            r.nak(ERR_EOF, offset=offset)
            return
        r.ack(f[offset : offset + min(size or MAX_DATA, MAX_DATA)], offset=offset)

    def _burst(self, r: _Reply, f: bytes, offset: int, size: int) -> None:
        """The rest of the file from ``offset`` in packets of the asked size (at most 239
        bytes), the last one flagged burst_complete; past the end: NAK end of file."""
        if offset >= len(f):
            r.nak(ERR_EOF, offset=offset)
            return
        step = min(size, MAX_DATA) if size > 0 else MAX_DATA
        while offset < len(f):
            chunk = f[offset : offset + step]
            r.ack(chunk, offset=offset, burst_complete=offset + len(chunk) >= len(f))
            offset += len(chunk)


class _Reply:
    """Replies to one request (each packet's seq one more than the last)."""

    def __init__(self, gl, link: int, peer: tuple[int, int], seq: int, session: int,
                 opcode: int) -> None:
        self._gl, self._link, self._peer = gl, link, peer
        self._seq, self.session, self._opcode = seq, session, opcode

    def _send(self, op: int, data: bytes, offset: int, burst_complete: bool) -> None:
        self._seq = (self._seq + 1) & 0xFFFF
        payload = HEADER.pack(self._seq, self.session, op, len(data), self._opcode,
                              1 if burst_complete else 0, 0, offset) + data
        payload += b"\0" * (251 - len(payload))
        self._gl.send_to(self._link, mav.MAVLink_file_transfer_protocol_message(
            0, self._peer[0], self._peer[1], payload))

    def ack(self, data: bytes = b"", *, offset: int = 0, burst_complete: bool = False) -> None:
        self._send(OP_ACK, data, offset, burst_complete)

    def nak(self, error: int, *, offset: int = 0) -> None:
        self._send(OP_NAK, bytes([error]), offset, False)
