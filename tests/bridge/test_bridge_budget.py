"""Serial budget: bits on the wire against the baud rate (10 bits a byte, full duplex).

The numbers are worked by hand from the frame sizes: HIL_SENSOR 12 + 65 = 77 B, an armed
HIL_ACTUATOR_CONTROLS 12 + 81 = 93 B (its last payload byte, ``mode``, is never zero when
armed, so it is never truncated), HEARTBEAT 12 + 9 = 21 B.
"""

from __future__ import annotations

import pytest

from hil_bridge.budget import SerialBudgetError, check_serial_budget, frame_bytes, serial_budget
from hil_bridge.codec import Encoder
from hil_bridge.records import ActuatorFrame


def test_frame_sizes_are_the_worst_case_of_the_codec():
    # GIVEN an armed actuator frame from the codec THEN it is as large as the budget says
    armed = Encoder(1, 1).actuator(ActuatorFrame(1, (0.5,) * 4 + (0.0,) * 12, 129, 1))
    assert len(armed) == frame_bytes(93) == 93
    assert frame_bytes(107) == 77 and frame_bytes(107, signed=True) == 90


def test_utilization_is_bits_per_second_over_baud():
    # GIVEN 800 Hz at 921600 baud
    b = serial_budget(921600, 800)
    # THEN up = (800 * 93 + 1 * 21) * 10 / 921600, down = 800 * 77 * 10 / 921600
    assert b.up_utilization == pytest.approx((800 * 93 + 21) * 10 / 921600, rel=1e-12)
    assert b.down_utilization == pytest.approx(800 * 77 * 10 / 921600, rel=1e-12)
    assert b.fits and b.utilization == b.up_utilization


def test_highest_rate_that_fits_is_the_largest_integer_rate_under_the_limit():
    # GIVEN 921600 baud: 0.9 * 921600 = 829440 bit/s; up needs r * 930 + 210 bit/s
    b = serial_budget(921600, 1000)
    assert b.max_sensor_rate_hz == (829440 - 210) // 930 == 891
    assert serial_budget(921600, 891).fits and not serial_budget(921600, 892).fits


def test_1khz_at_115200_is_refused_naming_the_rate_that_fits():
    # GIVEN 1 kHz HIL at 115200 baud WHEN checked THEN refused, naming 111 Hz (100 Hz standard)
    with pytest.raises(SerialBudgetError, match=r"highest sensor rate that fits is 111 Hz") as e:
        check_serial_budget(115200, 1000)
    assert "standard: 100 Hz" in str(e.value) and "807.5%" in str(e.value)


def test_1khz_armed_lockstep_does_not_fit_921600_baud():
    # GIVEN 1 kHz: 1000 * 93 B * 10 = 930 kbit/s up, more than 921.6 kbit/s of the line
    with pytest.raises(SerialBudgetError, match="891 Hz") as e:
        check_serial_budget(921600, 1000)
    assert "at least 1033567 baud" in str(e.value)


def test_1khz_fits_at_2_megabaud_and_the_utilization_is_printed():
    b = check_serial_budget(2_000_000, 1000)
    text = b.format()
    assert b.fits and "up  46.5%" in text and "fits" in text and "HIL_ACTUATOR_CONTROLS" in text


def test_override_turns_the_refusal_into_a_warning():
    with pytest.warns(RuntimeWarning, match="allowed by override"):
        b = check_serial_budget(115200, 1000, allow_over=True)
    assert not b.fits


def test_gps_truth_and_signing_are_added_to_their_direction():
    # GIVEN 250 Hz with GPS 10 Hz, truth 50 Hz, signed frames (+13 B each)
    b = serial_budget(921600, 250, gps_rate_hz=10, truth_rate_hz=50, signed=True)
    down = (250 * (77 + 13) + 10 * (51 + 13) + 50 * (76 + 13)) * 10
    assert b.down_bits_per_s == pytest.approx(down)


@pytest.mark.parametrize("bad", [dict(baud=0), dict(baud=9600.5), dict(sensor_rate_hz=-1.0)])
def test_bad_budget_input_is_named(bad):
    args = dict(baud=921600, sensor_rate_hz=250.0) | bad
    with pytest.raises(ValueError, match=next(iter(bad))):
        serial_budget(args.pop("baud"), args.pop("sensor_rate_hz"))


def test_budget_command_prints_the_utilization_or_refuses(capsys):
    import argparse

    from hil_bridge import cli

    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    # GIVEN 800 Hz at 921600 baud WHEN checked from the command line THEN printed, exit 0
    assert cli.main(p.parse_args(["budget", "--baud", "921600", "--rate-hz", "800"])) == 0
    out = capsys.readouterr().out
    assert "up  80.8%" in out and "fits" in out
    # AND 1 kHz at 115200 is refused with exit 1, naming 111 Hz
    assert cli.main(p.parse_args(["budget", "--baud", "115200", "--rate-hz", "1000"])) == 1
    assert "111 Hz" in capsys.readouterr().err
