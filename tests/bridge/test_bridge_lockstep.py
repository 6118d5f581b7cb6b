"""Lockstep protocol of both ends over the in-memory link (DESIGN §2, architecture §3).

Each test drives both ends from one thread (or a helper thread where the wall clock is
the subject) and checks one rule of the protocol against the counters.
"""

from __future__ import annotations

import threading
import time

import pytest
from bridge_helpers import actuator, gps, sensor, truth
from pymavlink.dialects.v20 import common as mavlink

from hil_bridge import ControllerEnd, LockstepTimeout, MavLink, SimulatorEnd, memory_pair
from hil_bridge.records import FIELDS_RESET


def _ends(policy: str = "strict", **kw):
    a, b = memory_pair()
    sim = SimulatorEnd(MavLink(a, 1, 200), policy=policy, **kw)
    ctl = ControllerEnd(MavLink(b, 1, 1), heartbeat=None)
    return sim, ctl


def test_strict_reply_answering_the_tick_is_returned_with_its_latency():
    # GIVEN one tick sent and answered
    sim, ctl = _ends()
    sim.send_tick(sensor(1000))
    s = ctl.poll(0.0)
    ctl.answer(actuator(s.t_us))
    # WHEN the simulator waits THEN it gets that reply and records one round trip
    r = sim.wait_reply()
    snap = sim.link.counters.snapshot()
    assert r.t_us == 1000 and snap.replies == 1 and snap.latency_count == 1
    assert 0 < snap.latency_max_us < 1e6


def test_strict_stale_reply_is_counted_and_does_not_answer():
    # GIVEN tick 2000 sent, and a reply stamped with the previous tick
    sim, ctl = _ends(reply_timeout_s=0.05)
    sim.send_tick(sensor(1000))
    ctl.answer(actuator(ctl.poll(0.0).t_us))
    sim.wait_reply()
    sim.send_tick(sensor(2000))
    ctl.poll(0.0)
    ctl.link.send(actuator(1000))  # a stale answer (bypasses ControllerEnd's check)
    # WHEN polled THEN nothing answers; the stale reply is counted; the tick stays 2000
    assert sim.poll_reply(0.0) is None
    assert sim.link.counters.snapshot().stale_replies == 1 and sim.t_us == 2000
    ctl.answer(actuator(2000))
    assert sim.poll_reply(0.0).t_us == 2000


def test_an_armed_reply_too_late_to_apply_is_remembered_as_the_vehicles_start():
    # GIVEN a real-time plant at tick 2000: the vehicle's disarmed answer to 1000 applied,
    # then its first armed answer, to 1000's successor 1500, arriving after tick 2000 went
    sim, ctl = _ends("px4", hold_timeout_s=0.05)
    sim.send_tick(sensor(1000))
    ctl.answer(actuator(ctl.poll(0.0).t_us, mode=1))  # disarmed
    sim.wait_reply()
    sim.send_tick(sensor(2000))
    ctl.link.send(actuator(1500))  # armed (mode 129), answering a tick the plant left
    # WHEN the plant polls THEN the late reply is not applied, but its time is kept
    assert sim.poll_reply(0.0) is None and sim.link.counters.snapshot().stale_replies == 1
    assert sim.first_stale_armed_t_us == 1500
    ctl.link.send(actuator(1200, mode=1))  # a later disarmed stale reply changes nothing
    sim.poll_reply(0.0)
    assert sim.first_stale_armed_t_us == 1500


def test_strict_missing_reply_raises_naming_tick_and_counters():
    # GIVEN a tick nobody answers and a 50 ms strict timeout
    sim, _ = _ends(reply_timeout_s=0.05)
    sim.send_tick(sensor(1000))
    sim.send_tick(sensor(2000))
    # WHEN the simulator waits THEN LockstepTimeout names tick 1, time_usec 2000, the counters
    t0 = time.perf_counter()
    with pytest.raises(LockstepTimeout) as err:
        sim.wait_reply()
    waited = time.perf_counter() - t0
    assert err.value.tick == 1 and err.value.t_us == 2000
    assert "tick 1" in str(err.value) and "ticks_sent 2" in str(err.value)
    assert err.value.counters.missing_replies == 1
    assert 0.04 <= waited < 1.0


def test_px4_reply_stamped_later_than_the_tick_answers_it():
    # GIVEN px4 policy; PX4 stamps its own clock, here 3 µs after the sensor time
    sim, ctl = _ends("px4")
    sim.send_tick(sensor(1000))
    ctl.poll(0.0)
    ctl.link.send(actuator(1003))
    # THEN the reply answers the tick
    assert sim.poll_reply(0.0).t_us == 1003
    # AND a reply older than the next tick is stale
    sim.send_tick(sensor(2000))
    ctl.link.send(actuator(1999))
    assert sim.poll_reply(0.0) is None
    assert sim.link.counters.snapshot().stale_replies == 1


def test_px4_missing_reply_holds_the_last_command_after_the_hold_timeout():
    # GIVEN px4 policy with a 20 ms hold and one answered tick
    sim, ctl = _ends("px4", hold_timeout_s=0.02)
    sim.send_tick(sensor(1000))
    ctl.answer(actuator(ctl.poll(0.0).t_us, controls=(0.3,) * 16))
    first = sim.wait_reply()
    # WHEN the next tick gets no answer
    sim.send_tick(sensor(2000))
    t0 = time.perf_counter()
    held = sim.wait_reply()
    waited = time.perf_counter() - t0
    # THEN the last command is held after about the hold timeout, and counted
    assert held is first and held.controls[0] == pytest.approx(0.3)
    assert sim.link.counters.snapshot().missing_replies == 1
    assert 0.015 <= waited < 0.5


def test_px4_missing_first_reply_has_nothing_to_hold():
    sim, _ = _ends("px4", hold_timeout_s=0.01)
    sim.send_tick(sensor(1000))
    with pytest.raises(LockstepTimeout, match="no earlier command"):
        sim.wait_reply()


def test_second_answer_to_the_same_tick_is_a_counted_duplicate():
    sim, ctl = _ends()
    sim.send_tick(sensor(1000))
    ctl.poll(0.0)
    ctl.link.send(actuator(1000))
    ctl.link.send(actuator(1000))
    assert sim.poll_reply(0.0).t_us == 1000
    assert sim.poll_reply(0.0) is None
    assert sim.link.counters.snapshot().duplicate_replies == 1


def test_controller_returns_each_time_once_and_counts_repeats_and_stale():
    # GIVEN sensor frames 1000, 1000 (repeat), 2000, 1500 (older)
    sim, ctl = _ends()
    for t in (1000, 1000, 2000, 1500):
        sim.link.send(sensor(t))
    # WHEN the controller polls and answers THEN it sees 1000 then 2000 only
    seen = []
    while (s := ctl.poll(0.0)) is not None:
        seen.append(s.t_us)
        ctl.answer(actuator(s.t_us))
    snap = ctl.link.counters.snapshot()
    assert seen == [1000, 2000]
    assert (snap.duplicate_sensor, snap.stale_sensor, snap.sensors_answered) == (1, 1, 2)


def test_controller_latest_only_returns_the_newest_and_counts_the_skipped():
    # GIVEN three sensor frames queued (a real-time vehicle fell behind)
    sim, ctl = _ends()
    for t in (1000, 2000, 3000):
        sim.link.send(sensor(t))
    # WHEN it polls for the latest only THEN it gets 3000; 1000 and 2000 are skipped
    s = ctl.poll(0.0, latest_only=True)
    assert s.t_us == 3000
    ctl.answer(actuator(3000))
    assert ctl.link.counters.snapshot().skipped_sensor == 2
    assert ctl.poll(0.0) is None


def test_poll_newest_skips_a_backlog_and_looks_for_one_only_every_64th_poll_in_lockstep():
    # GIVEN a vehicle end whose link reads are counted
    sim, ctl = _ends()
    reads = [0]
    recv = ctl.link.recv

    def counted(timeout_s):
        reads[0] += 1
        return recv(timeout_s)

    ctl.link.recv = counted
    # WHEN a real-time plant has queued 5 ticks (each its own write, as over UDP)
    for t in range(1, 6):
        sim.link.send(sensor(1000 * t))
    s = ctl.poll_newest(0.0)
    # THEN the newest is answered, the 4 older ones skipped and never returned
    assert s.t_us == 5000
    ctl.answer(actuator(5000))
    assert ctl.link.counters.snapshot().skipped_sensor == 4 and ctl.poll_newest(0.0) is None
    # WHEN then flown in lockstep (the next tick only after the answer) for 640 ticks
    reads[0] = 0
    for k in range(640):
        t = 6000 + 1000 * k
        sim.send_tick(sensor(t))
        assert ctl.poll_newest(0.0).t_us == t
        ctl.answer(actuator(t))
        assert sim.wait_reply().t_us == t
    # THEN every tick was answered, nothing skipped, and the reads that look for a queue
    # were one in 64 polls (one read a tick, plus 10 looks: the first right after the
    # backlog, then every 64th poll)
    snap = ctl.link.counters.snapshot()
    assert snap.skipped_sensor == 4 and snap.sensors_answered == 641
    assert reads[0] == 640 + 10


def test_send_tick_skips_absent_extras():
    # GIVEN a tick without a GPS fix this time (the plant's frames() gives None)
    sim, ctl = _ends()
    sim.send_tick(sensor(1000), extras=(None, truth(1000)))
    assert ctl.poll(0.0).t_us == 1000 and ctl.latest_gps is None
    assert ctl.latest_truth.t_us == 1000


def test_controller_must_answer_before_polling_again_and_with_the_same_time():
    sim, ctl = _ends()
    sim.link.send(sensor(1000))
    sim.link.send(sensor(2000))
    s = ctl.poll(0.0)
    with pytest.raises(RuntimeError, match="not been answered"):
        ctl.poll(0.0)
    with pytest.raises(ValueError, match="does not answer"):
        ctl.answer(actuator(999))
    ctl.answer(actuator(s.t_us))
    with pytest.raises(RuntimeError, match="no sensor frame"):
        ctl.answer(actuator(s.t_us))


def test_controller_keeps_the_latest_truth_and_gps_of_the_tick():
    # GIVEN a tick sent with its GPS fix and ground truth
    sim, ctl = _ends()
    sim.send_tick(sensor(5000), extras=(gps(5000), truth(5000)))
    # WHEN the controller polls the sensor frame THEN truth and GPS of that tick are there
    s = ctl.poll(0.0)
    assert s.t_us == 5000
    assert ctl.latest_truth.t_us == 5000 and ctl.latest_gps.t_us == 5000


def test_controller_restarts_its_sequence_on_a_reset_frame():
    sim, ctl = _ends()
    sim.link.send(sensor(9000))
    ctl.answer(actuator(ctl.poll(0.0).t_us))
    # GIVEN the simulator restarted at time 1000 with the reset bit
    sim.link.send(sensor(1000, fields_updated=0x1FFF | FIELDS_RESET))
    assert ctl.poll(0.0).t_us == 1000


def test_simulator_rejects_time_going_backwards():
    sim, _ = _ends()
    sim.send_tick(sensor(2000))
    with pytest.raises(ValueError, match="must increase"):
        sim.send_tick(sensor(1000))


def test_non_hil_messages_reach_other_messages_and_wrong_way_hil_is_counted():
    sim, ctl = _ends()
    ctl.link.send(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3))
    ctl.link.send(sensor(1))  # a HIL_SENSOR going up: unexpected
    sim.send_tick(sensor(1000))
    assert sim.poll_reply(0.0) is None
    assert [m.get_type() for m in sim.other_messages] == ["HEARTBEAT"]
    assert sim.link.counters.snapshot().unexpected_msgid == 1


def test_controller_sends_heartbeats_until_sensor_data_flows():
    # GIVEN a controller with the default heartbeat every 20 ms and no simulator yet
    a, b = memory_pair()
    sim_link = MavLink(a, 1, 200)
    ctl = ControllerEnd(MavLink(b, 1, 1), heartbeat_interval_s=0.02)
    # WHEN it polls for 0.11 s THEN about 6 HEARTBEATs went out
    assert ctl.poll(0.11) is None
    beats = _drain(sim_link)
    assert 4 <= len(beats) <= 8 and all(m.get_type() == "HEARTBEAT" for m in beats)
    # AND once a sensor frame came, no more
    sim_link.send(sensor(1000))
    ctl.answer(actuator(ctl.poll(0.1).t_us))
    _drain(sim_link)
    assert ctl.poll(0.05) is None
    assert [m for m in _drain(sim_link) if not hasattr(m, "t_us")] == []


def _drain(link: MavLink) -> list:
    out = []
    while True:
        got = link.recv(0.0)
        if not got and not link.had_data:
            return out
        out.extend(got)


def test_strict_boot_resends_tick0_until_the_late_controller_answers():
    # GIVEN a controller that starts answering 150 ms after the simulator boots
    sim, ctl = _ends()
    answered = []

    def vehicle():
        time.sleep(0.15)
        s = ctl.poll(1.0)
        answered.append(s.t_us)
        ctl.answer(actuator(s.t_us))
        while ctl.poll(0.1) is not None:  # repeats are not returned
            answered.append("again")

    th = threading.Thread(target=vehicle)
    th.start()
    calls = []

    def frames(k):
        calls.append(k)
        return sensor(1000), (truth(1000),)

    t0 = time.perf_counter()
    r = sim.boot(frames, timeout_s=5.0, resend_interval_s=0.02)
    booted_s = time.perf_counter() - t0
    th.join(5.0)
    # THEN tick 0's frames were sent every 20 ms (no faster, however late the answer came
    # on a loaded host), unchanged, and answered once
    assert r.t_us == 1000 and sim.t_us == 1000 and sim.tick == 0 and calls == [0]
    assert 4 <= sim.boot_frames_sent <= booted_s / 0.02 + 2
    assert answered == [1000]
    snap = ctl.link.counters.snapshot()
    assert snap.duplicate_sensor == sim.boot_frames_sent - 1


def test_px4_boot_runs_the_clock_until_the_first_reply():
    # GIVEN px4 policy at 200 Hz and a vehicle that answers whatever it sees after 100 ms
    sim, ctl = _ends("px4")

    def vehicle():
        time.sleep(0.1)
        s = ctl.poll(1.0)
        ctl.answer(actuator(s.t_us))

    th = threading.Thread(target=vehicle)
    th.start()
    r = sim.boot(lambda k: (sensor((k + 1) * 5000), ()), rate_hz=200.0, timeout_s=5.0)
    th.join(5.0)
    # THEN time advanced one tick per 5 ms of wall clock (about 20 ticks), answered by tick 0
    assert 10 <= sim.tick <= 40 and sim.t_us == (sim.tick + 1) * 5000
    assert r.t_us == 5000 and sim.last_command is r


def test_boot_gives_up_with_lockstep_timeout():
    sim, _ = _ends()
    with pytest.raises(LockstepTimeout, match="boot"):
        sim.boot(lambda k: (sensor(1000), ()), timeout_s=0.1)


def test_vehicle_follows_a_restarted_simulator_over_tcp():
    # GIVEN a vehicle on tcp: that answered tick 5000 of a first simulator
    from hil_bridge import open_transport

    srv1 = open_transport("tcpin:127.0.0.1:0")
    port = srv1.local_address[1]
    sim1 = SimulatorEnd(MavLink(srv1, 1, 200))
    ctl = ControllerEnd(MavLink(open_transport(f"tcp:127.0.0.1:{port}", retry_interval_s=0.02),
                                1, 1), heartbeat=None)  # fmt: skip
    try:
        assert srv1.wait_for_peer(2.0)
        sim1.send_tick(sensor(5000))
        ctl.answer(actuator(ctl.poll(2.0).t_us))
        assert sim1.wait_reply().t_us == 5000
        # WHEN the simulator restarts on the same port with its clock from 1000
        sim1.link.close()
        srv2 = open_transport(f"tcpin:127.0.0.1:{port}")
        sim2 = SimulatorEnd(MavLink(srv2, 1, 200))
        try:
            deadline = time.monotonic() + 2.0  # one thread: poll both until they meet
            while srv2.peer is None and time.monotonic() < deadline:
                assert ctl.poll(0.02) is None  # sees the loss, dials again
                sim2.link.recv(0.0)
            assert srv2.peer is not None
            sim2.send_tick(sensor(1000))
            # THEN the vehicle takes tick 1000 as new (not stale) and answers it
            s = ctl.poll(2.0)
            assert s is not None and s.t_us == 1000
            ctl.answer(actuator(1000))
            assert sim2.wait_reply().t_us == 1000
            snap = ctl.link.counters.snapshot()
            assert snap.peer_losses == 1 and snap.peer_connects == 2 and snap.stale_sensor == 0
        finally:
            sim2.link.close()
    finally:
        ctl.link.close()
