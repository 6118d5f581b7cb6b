"""The plant on the JSON link (``plant.process.simulator_json.JsonPlantLoop``) against a
scripted SITL: one step per new frame, repeats answered again, bad input counted by name,
quad-X signs."""

from __future__ import annotations

import json
import socket
import threading

import pytest

from plant.model.setup import PlantSetup
from plant.physics.simulator import Simulator
from plant.process.ardupilot_json import ARDUPILOT_GEOMETRY, encode_servo_packet
from plant.process.simulator_json import JsonPlantLoop, parse_json_url

SITL = ("127.0.0.1", 5555)  # the sender address handle() is told (no socket for these)
IDLE = (1000,) * 16


@pytest.fixture
def make_loop():
    made = []

    def make(**setup) -> JsonPlantLoop:
        base = {"geometry": ARDUPILOT_GEOMETRY, "start": "ground", "seed": 3}
        sim = Simulator(PlantSetup(**(base | setup)))
        loop = JsonPlantLoop(sim, "127.0.0.1", 0)
        made.append(loop)
        return loop

    yield make
    for loop in made:
        loop.close()
        loop.sim.close()


def _state(reply: bytes) -> dict:
    return json.loads(reply.decode("ascii").strip())


def test_one_step_per_new_frame_repeat_answered_again(make_loop):
    # GIVEN the plant at 1 kHz
    loop = make_loop()
    # WHEN SITL sends frames 0, 1, then 1 again (its re-send after a lost state), then 2
    r0 = loop.handle(encode_servo_packet(1000, 0, IDLE), SITL)
    r1 = loop.handle(encode_servo_packet(1000, 1, IDLE), SITL)
    r1b = loop.handle(encode_servo_packet(1000, 1, IDLE), SITL)
    r2 = loop.handle(encode_servo_packet(1000, 2, IDLE), SITL)
    # THEN three ticks are simulated, the repeat gets the same bytes, time runs 1 ms a frame
    assert loop.ticks == 3
    assert r1b == r1
    assert [_state(r)["timestamp"] for r in (r0, r1, r2)] == [0.002, 0.003, 0.004]
    assert loop.counters.repeats == 1 and loop.counters.packets_in == 4


def test_state_is_the_plant_at_rest(make_loop):
    # GIVEN the vehicle resting on the ground, ArduCopter disarmed (PWM at MOT_PWM_MIN)
    loop = make_loop()
    st = None
    for k in range(50):
        st = _state(loop.handle(encode_servo_packet(1000, k, IDLE), SITL))
    # THEN the state is at rest: specific force -g along body z (plus IMU noise and bias),
    # level quaternion, no velocity, body origin on the ground (z = - half height)
    assert st["imu"]["accel_body"][2] == pytest.approx(-9.80665, abs=0.3)
    assert st["quaternion"] == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-4)
    assert st["velocity"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-3)
    assert st["position"][2] == pytest.approx(-loop.sim.setup.vehicle.collision_half_extents_m[2],
                                              abs=2e-3)
    assert loop.sim.t_start_us is None  # never armed: no flight start


@pytest.mark.parametrize(
    ("pwm_left", "pwm_right", "sign"), [(1700, 1600, +1), (1600, 1700, -1)],
    ids=["left-faster-rolls-right", "right-faster-rolls-left"],
)
def test_quad_x_order_rolls_the_right_way(make_loop, pwm_left, pwm_right, sign):
    # GIVEN ArduCopter's quad-X: 1 front-right, 2 rear-left, 3 front-left, 4 rear-right,
    # and the plant hovering (held at 5 m until the first armed frame)
    loop = make_loop(start="hover", start_height_m=5.0)
    pwm = (pwm_right, pwm_left, pwm_left, pwm_right, *(1000,) * 12)
    # WHEN the left motors (2, 3) run faster than the right ones (1, 4) for 50 ms
    st = None
    for k in range(50):
        st = _state(loop.handle(encode_servo_packet(1000, k, pwm), SITL))
    # THEN the vehicle rolls right (p > 0 in FRD), with no pitch or yaw rate to speak of
    p, q, r = loop.sim.state.omega_B_rad_s
    assert sign * p > 0.2
    assert abs(q) < 0.05 * abs(p) and abs(r) < 0.05 * abs(p)
    assert sign * st["imu"]["gyro"][0] > 0.15  # what SITL gets (gyro with noise)


def test_bad_input_counted_by_name_never_stepped(make_loop):
    loop = make_loop()
    good = encode_servo_packet(1000, 10, IDLE)
    assert loop.handle(good, SITL) is not None
    # WHEN garbage arrives: short, wrong magic, frame rate 0, a count that jumps back, and a
    # valid packet from another address
    bad = [
        (good[:20], SITL),
        (b"\x00\x01" + good[2:], SITL),
        (encode_servo_packet(0, 11, IDLE), SITL),
        (encode_servo_packet(1000, 3, IDLE), SITL),
        (encode_servo_packet(1000, 11, IDLE), ("127.0.0.1", 6666)),
    ]
    answers = [loop.handle(raw, addr) for raw, addr in bad]
    # THEN nothing is answered or stepped, and each is counted under its name
    assert answers == [None] * 5
    assert loop.ticks == 1
    c = loop.counters
    assert {k: v for k, v in c.bad.items() if v} == {
        "short_packet": 1, "wrong_magic": 1, "frame_rate_zero": 1,
        "frame_count_backwards": 1, "foreign_sender": 1,
    }
    assert "frame count 3 after 10" in c.last_bad["frame_count_backwards"]
    assert "wrong_magic 1" in c.format(loop.url)
    # AND the link goes on: the next frame is stepped
    assert loop.handle(encode_servo_packet(1000, 11, IDLE), SITL) is not None
    assert loop.ticks == 2


def test_frame_rate_mismatch_counted(make_loop):
    # GIVEN SITL's default SIM_RATE_HZ 1200 and a 1 kHz plant: stepped at the plant's rate,
    # counted (the readme: the physics backend is free to ignore the frame rate)
    loop = make_loop()
    loop.handle(encode_servo_packet(1200, 0, IDLE), SITL)
    assert loop.counters.rate_mismatch == 1 and loop.ticks == 1


def test_over_udp_run_ends_when_the_peer_goes_silent(make_loop):
    # GIVEN the loop serving on a free UDP port, a short peer timeout
    loop = make_loop()
    loop.peer_timeout_s = 0.3
    out = {}
    th = threading.Thread(target=lambda: out.setdefault("r", loop.run()), daemon=True)
    th.start()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(5.0)
        # WHEN a peer sends 20 frames, each after the answer to the last, plus one garbage
        s.sendto(b"garbage", (loop.host, loop.port))
        times = []
        for k in range(20):
            s.sendto(encode_servo_packet(1000, k, IDLE), (loop.host, loop.port))
            times.append(_state(s.recv(4096))["timestamp"])
    th.join(10.0)
    # THEN every frame was answered in order, the run ended on the silence, garbage counted
    assert times == pytest.approx([0.002 + 0.001 * k for k in range(20)])
    res = out["r"]
    assert res.ended == "peer_lost" and res.ticks == 20
    assert res.counters.bad["short_packet"] == 1


@pytest.mark.parametrize(
    ("url", "expect"),
    [("json:127.0.0.1", ("127.0.0.1", 9002)), ("json:127.0.0.1:9012", ("127.0.0.1", 9012))],
)
def test_json_url(url, expect):
    assert parse_json_url(url) == expect


@pytest.mark.parametrize("url", ["json:", "json:127.0.0.1:x", "udp:127.0.0.1:9002"])
def test_bad_json_url(url):
    with pytest.raises(ValueError, match="json"):
        parse_json_url(url)
