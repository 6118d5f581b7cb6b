"""The result table on disk (torn lines, another campaign's folder, exact floats) and the
report's arithmetic (pass criteria, rank correlation)."""

from __future__ import annotations

import math

import pytest
from campaign_helpers import CAMPAIGN, write_campaign

from missions.campaign_file import CampaignError, load_campaign
from missions.campaign_report import meets, spearman
from missions.campaign_store import RESULTS_FILE, open_store, read_rows
from missions.metrics import PAPER


def _row(campaign, k: int, **figures) -> dict:
    f = campaign.flight(k)
    return {
        "flight": k,
        "sample": f.sample,
        "law": f.law,
        "status": "ok",
        "message": "",
        "wall_s": 1.25,
        **f.values,
        **figures,
    }


def test_rows_read_back_bit_for_bit_and_a_torn_last_line_is_dropped(tmp_path):
    campaign = load_campaign(write_campaign(tmp_path / "c"))
    out = tmp_path / "out"
    store = open_store(out, campaign)
    a = _row(campaign, 0, rms_err_deg=0.1 + 0.2, rise_time_s=None)
    b = _row(campaign, 1, rms_err_deg=1 / 3, status="failed", message="RunError: boom\nline 2")
    assert store.append(a) and store.append(b) and not store.append(a)  # kept once
    store.close()
    # GIVEN a driver killed in the middle of writing a third row
    with open(out / RESULTS_FILE, "a", encoding="utf-8") as f:
        f.write("2,1,paper,ok,,0.5,0.8")
    # WHEN the folder is re-opened to resume
    again = open_store(out, campaign)
    again.close()
    rows = read_rows(out / RESULTS_FILE)
    # THEN the two whole rows are there, floats exact, None kept, the torn line gone
    assert sorted(rows) == [0, 1] and sorted(again.rows) == [0, 1]
    assert rows[0]["rms_err_deg"] == 0.1 + 0.2 and rows[0]["rise_time_s"] is None
    assert rows[0]["mass_kg"] == campaign.flight(0).values["mass_kg"]
    assert rows[1]["message"] == "RunError: boom | line 2" and rows[1]["status"] == "failed"
    assert isinstance(rows[0]["seed"], int)


def test_a_folder_of_another_campaign_is_refused(tmp_path):
    a = load_campaign(write_campaign(tmp_path / "a"))
    b = load_campaign(write_campaign(tmp_path / "b", CAMPAIGN.replace("seed = 5", "seed = 8")))
    open_store(tmp_path / "out", a).close()
    with pytest.raises(CampaignError, match="holds the results of another campaign"):
        open_store(tmp_path / "out", b)


def test_a_flight_meets_the_figures_only_if_it_flew_and_every_metric_is_within():
    crit = {"rise_time_s": PAPER.rise_time_s, "overshoot_pct": PAPER.overshoot_pct}
    assert meets({"status": "ok", "rise_time_s": 0.2, "overshoot_pct": 6.0}, crit) == {
        "rise_time_s": True,
        "overshoot_pct": True,
    }
    assert (
        meets({"status": "ok", "rise_time_s": None, "overshoot_pct": 1.0}, crit)["rise_time_s"]
        is False
    )  # never reached 90 %
    failed = {"status": "lost control", "rise_time_s": 0.1, "overshoot_pct": 1.0}
    assert not any(meets(failed, crit).values())


def test_spearman_rank_correlation():
    # scipy.stats.spearmanr([1, 2, 3, 4, 5], [5, 6, 7, 8, 7]) = 0.8207826816681233 (ties)
    assert math.isclose(spearman([1, 2, 3, 4, 5], [5, 6, 7, 8, 7]), 0.8207826816681233)
    x = [0.3, 1.0, 2.5, 4.0, 7.0, 9.5]
    assert math.isclose(spearman(x, [math.exp(v) for v in x]), 1.0)  # any monotone map
    assert math.isclose(spearman(x, [-v for v in x]), -1.0)
    assert spearman(x, [1.0] * 6) is None  # a constant has no rank order


def test_a_row_s_status_is_the_runner_s_verdict():
    from missions.campaign_engine import flight_status

    lost = {
        "status": "lost control",
        "verdict": {"status": "lost control", "t_s": 3.214, "reason": "attitude error 97.3 deg"},
    }
    assert flight_status(lost) == ("lost control", "at t = 3.214 s: attitude error 97.3 deg")
    assert flight_status({"status": "ok", "verdict": {"status": "ok"}}) == ("ok", "")
    assert flight_status({"tracking": {}}) == ("ok", "")  # a runner without verdicts
