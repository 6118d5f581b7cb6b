"""Campaign files: refused before anything flies, with file, key, value and what is allowed;
draws that depend on the campaign seed, the sample and the parameter alone."""

from __future__ import annotations

import math
import statistics

import pytest
from campaign_helpers import CAMPAIGN, write_campaign

from missions.campaign_file import (
    PAPER_CRITERIA,
    CampaignError,
    flyable_laws,
    load_campaign,
)
from missions.campaign_params import Distribution, draw_sample, uniform_number


def _refused(tmp_path, text: str, base: str | None = None) -> str:
    path = write_campaign(tmp_path, text) if base is None else write_campaign(tmp_path, text, base)
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    msg = str(err.value)
    assert msg.startswith(str(path)), msg  # the file
    return msg


def _with_parameter(line: str) -> str:
    return CAMPAIGN + line + "\n"


def test_min_above_max_is_refused(tmp_path):
    # GIVEN a uniform distribution with min > max  THEN the key, the value and the rule
    msg = _refused(
        tmp_path,
        _with_parameter('moment_coefficient_m = { dist = "uniform", min = 0.03, max = 0.02 }'),
    )
    assert "[parameters] moment_coefficient_m" in msg
    assert "min = 0.03 > max = 0.02" in msg and "min <= max" in msg


def test_unknown_parameter_is_refused_with_the_known_ones(tmp_path):
    msg = _refused(
        tmp_path, _with_parameter('wing_span_m = { dist = "uniform", min = 1, max = 2 }')
    )
    assert "[parameters] wing_span_m" in msg and "unknown parameter" in msg
    assert "mass_kg" in msg and "motor_efficiency_1" in msg  # what is allowed


def test_a_normal_mass_that_could_draw_a_negative_mass_is_refused(tmp_path):
    # GIVEN a normal mass without bounds (its support reaches below zero)
    text = CAMPAIGN.replace(
        'mass_kg = { dist = "uniform", min = 0.7, max = 0.9 }',
        'mass_kg = { dist = "normal", mean = 0.8, std = 0.1 }',
    )
    msg = _refused(tmp_path, text)
    # THEN it names the key, the value it could draw and the allowed range of a mass
    assert "[parameters] mass_kg" in msg and "without min" in msg and "-inf" in msg
    assert "[0.05, 50.0] kg" in msg


def test_a_bounded_distribution_reaching_a_negative_mass_is_refused(tmp_path):
    text = CAMPAIGN.replace("min = 0.7, max = 0.9", "min = -0.1, max = 0.9")
    msg = _refused(tmp_path, text)
    assert "[parameters] mass_kg" in msg and "a draw can be -0.1" in msg


def test_unknown_law_is_refused_with_the_flyable_ones(tmp_path):
    msg = _refused(tmp_path, CAMPAIGN.replace('["paper", "px4"]', '["paper", "pid"]'))
    assert "[campaign] laws" in msg and "'pid': unknown law" in msg
    for label in flyable_laws():
        assert repr(label) in msg


def test_the_laws_are_evaluate_s_registry():
    # THEN a campaign flies exactly the in-memory laws quadhil evaluate flies
    from missions.evaluate_matrix import LAWS

    assert list(flyable_laws()) == [label for label, _, _ in LAWS]


def test_a_sample_no_vehicle_can_fly_is_refused_before_flying(tmp_path):
    # GIVEN each bound valid alone, but a heavy vehicle with a weak c_f that cannot hover
    text = _with_parameter(
        'thrust_coefficient_N_s2_rad2 = { dist = "uniform", min = 2.0e-6, max = 5.57e-6 }'
    ).replace("min = 0.7, max = 0.9", "min = 0.7, max = 1.5")
    msg = _refused(tmp_path, text)
    assert "sample" in msg and "cannot hover" in msg


def test_a_base_mission_that_switches_the_adaptation_is_refused(tmp_path):
    base = (
        '[mission]\nduration_s = 3.0\nlink = "memory"\n[[event]]\nt_s = 0.5\n'
        'action = "adaptation"\nenabled = true\n[[event]]\nt_s = 1.0\naction = "roll_pulses"\n'
        "amplitude_deg = 20.0\nwidth_s = 0.35\n"
    )
    msg = _refused(tmp_path, CAMPAIGN, base)
    assert "[campaign] mission" in msg and "the campaign's laws set it" in msg


def test_unknown_criterion_is_refused(tmp_path):
    msg = _refused(tmp_path, CAMPAIGN + "[criteria]\nsettling_s = 1.0\n")
    assert "[criteria] settling_s" in msg and "rise_time_s" in msg


def test_criteria_default_to_the_paper_s_figures(tmp_path):
    c = load_campaign(write_campaign(tmp_path, CAMPAIGN + "[criteria]\nrise_time_s = 0.25\n"))
    assert c.criteria == dict(PAPER_CRITERIA, rise_time_s=0.25)
    assert PAPER_CRITERIA["rise_time_s"] == 0.21 and PAPER_CRITERIA["overshoot_pct"] == 6.0


def test_flight_k_depends_on_the_campaign_seed_sample_and_parameter_alone(tmp_path):
    # GIVEN the campaign, and the same campaign listing one parameter more and more samples
    a = load_campaign(write_campaign(tmp_path / "a", CAMPAIGN))
    more = CAMPAIGN.replace("samples = 3", "samples = 5") + (
        'gyro_noise_scale = { dist = "log-uniform", min = 0.5, max = 2.0 }\n'
    )
    b = load_campaign(write_campaign(tmp_path / "b", more))
    # WHEN flight 3 is built first, last, or alone  THEN the same parameters
    for k in (3, 0, 5):
        fa, fb = a.flight(k), b.flight(k)
        assert fa.law == fb.law and fa.sample == fb.sample
        assert fa.values == {n: v for n, v in fb.values.items() if n != "gyro_noise_scale"}
    assert a.flight(3) == a.flight(3)
    # AND another campaign seed draws other values
    c = load_campaign(write_campaign(tmp_path / "c", CAMPAIGN.replace("seed = 5", "seed = 6")))
    assert c.flight(3).values["mass_kg"] != a.flight(3).values["mass_kg"]
    # AND a campaign extended by samples keeps its fingerprint (its flights are the same)
    extended = CAMPAIGN.replace("samples = 3", "samples = 9")
    assert load_campaign(write_campaign(tmp_path / "d", extended)).fingerprint == a.fingerprint


def test_distributions_draw_inside_their_support_with_their_shape():
    # GIVEN 4000 uniform numbers of one campaign seed
    us = [uniform_number(7, k, "mass_kg") for k in range(4000)]
    assert all(0.0 <= u < 1.0 for u in us)
    uni = [Distribution("uniform", 1.0, 3.0).draw(u) for u in us]
    assert min(uni) >= 1.0 and max(uni) <= 3.0
    assert abs(statistics.fmean(uni) - 2.0) < 0.05  # 4 sigma of the mean of 4000 draws
    # truncated normal: inside [lo, hi]; untruncated part keeps mean and std
    nd = [Distribution("normal", -1.0, 1.0, mean=0.0, std=1.0).draw(u) for u in us]
    assert min(nd) >= -1.0 and max(nd) <= 1.0
    wide = [Distribution("normal", mean=5.0, std=2.0).draw(u) for u in us]
    assert abs(statistics.fmean(wide) - 5.0) < 0.15 and abs(statistics.stdev(wide) - 2.0) < 0.1
    # truncated to [0, 1] of N(0, 1): mean = phi(0) - phi(1) / (Phi(1) - Phi(0)) = 0.4599
    half = [Distribution("normal", 0.0, 1.0, mean=0.0, std=1.0).draw(u) for u in us]
    assert abs(statistics.fmean(half) - 0.4599) < 0.02
    # log-uniform: the median is the geometric mean of the bounds
    lu = [Distribution("log-uniform", 1e-6, 1e-4).draw(u) for u in us]
    assert abs(math.log10(statistics.median(lu)) + 5.0) < 0.05
    ch = [Distribution("choice", values=(0.0, 0.04, 0.08)).draw(u) for u in us]
    assert set(ch) == {0.0, 0.04, 0.08} and abs(ch.count(0.04) / 4000 - 1 / 3) < 0.03


def test_every_sample_draws_its_own_mission_seed():
    seeds = {draw_sample(1, k, {})["seed"] for k in range(50)}
    assert len(seeds) == 50 and all(0 <= s < 2**32 for s in seeds)


def test_the_shipped_campaigns_load():
    # GIVEN robustness-200 (every sample checked) and the cluster-sized robustness-5000
    small = load_campaign("robustness-200")
    assert small.n_flights == 200 and small.laws == ("paper", "paper-baseline", "px4", "lee")
    big = load_campaign("robustness-5000", check_samples=False)
    assert big.n_flights == 5000 and big.criteria == PAPER_CRITERIA


def test_a_campaign_that_is_not_utf8_is_named_with_the_byte_offset(tmp_path):
    # GIVEN a campaign file holding a Latin-1 byte (0xE9) at byte offset 20, line 2
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'[campaign]\nname = "d\xe9mo"\n')
    # WHEN loaded THEN a CampaignError (not a traceback) names the file, byte, offset, line
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    for word in (str(path), "not UTF-8", "0xe9", "byte offset 20", "line 2"):
        assert word in str(err.value), str(err.value)


def test_a_campaign_key_given_twice_is_named_with_its_table(tmp_path):
    # GIVEN a campaign whose [campaign] table gives `samples` twice
    msg = _refused(tmp_path, CAMPAIGN.replace("[campaign]\n", "[campaign]\nsamples = 4\n", 1))
    # THEN the key and the table are named (tomllib itself names only the line)
    assert "the key samples of [campaign] is given twice" in msg, msg


def test_a_campaign_directory_is_named_as_a_directory(tmp_path):
    # GIVEN a directory named like a campaign WHEN loaded THEN the error says what it is
    folder = tmp_path / "sweep.toml"
    folder.mkdir()
    with pytest.raises(CampaignError, match="is a directory") as err:
        load_campaign(folder)
    assert "no such file" not in str(err.value)
