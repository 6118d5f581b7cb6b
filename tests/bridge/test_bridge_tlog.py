"""Tlog format and flushing: what pymavlink's reader expects, written in whole records."""

from __future__ import annotations

import struct
import time

import pytest
from bridge_helpers import actuator, sensor
from pymavlink import mavutil

from hil_bridge import MavLink, memory_pair
from hil_bridge.codec import Encoder
from hil_bridge.tlog import TlogWriter


def test_records_are_a_big_endian_unix_microsecond_stamp_then_the_frame(tmp_path):
    # GIVEN two frames written with known stamps
    path = tmp_path / "a.tlog"
    enc = Encoder(1, 200)
    f1, f2 = enc.sensor(sensor(1)), enc.actuator(actuator(1))
    with TlogWriter(path) as w:
        w.write(f1, t_unix_us=1_700_000_000_000_001)
        w.write(f2, t_unix_us=1_700_000_000_000_002)
    data = path.read_bytes()
    # THEN the file is stamp + frame, twice, and pymavlink reads the stamps and messages back
    assert (
        data
        == struct.pack(">Q", 1_700_000_000_000_001)
        + f1
        + struct.pack(">Q", 1_700_000_000_000_002)
        + f2
    )
    log = mavutil.mavlink_connection(str(path))
    m1, m2 = log.recv_match(), log.recv_match()
    assert m1.get_type() == "HIL_SENSOR" and m2.get_type() == "HIL_ACTUATOR_CONTROLS"
    assert m1._timestamp == pytest.approx(1_700_000_000.000001)


def test_frames_reach_the_file_every_n_frames(tmp_path):
    # GIVEN a writer flushing every 4 frames, with a long interval
    path = tmp_path / "b.tlog"
    w = TlogWriter(path, flush_frames=4, flush_interval_s=60.0)
    f = Encoder(1, 1).actuator(actuator(1))
    for _ in range(3):
        w.write(f)
    assert path.stat().st_size == 0  # buffered
    w.write(f)
    assert path.stat().st_size == 4 * (8 + len(f))  # one write of whole records
    w.close()


def test_an_idle_link_flushes_its_tlog_after_the_interval(tmp_path):
    # GIVEN a link whose tlog flushes every 20 ms, one frame sent, then silence
    a, _ = memory_pair()
    path = tmp_path / "c.tlog"
    link = MavLink(a, 1, 200, tlog_path=path, tlog_flush_interval_s=0.02)
    link.send(sensor(1))
    assert path.stat().st_size == 0
    time.sleep(0.03)
    # WHEN the link polls and nothing comes THEN the buffered frame is written
    assert link.recv(0.0) == []
    assert path.stat().st_size > 0
    link.close()


def test_bad_writer_settings_are_refused(tmp_path):
    with pytest.raises(ValueError, match="flush_frames"):
        TlogWriter(tmp_path / "x.tlog", flush_frames=0)
    with pytest.raises(ValueError, match="flush_interval_s"):
        TlogWriter(tmp_path / "x.tlog", flush_interval_s=0)
