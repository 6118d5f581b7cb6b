"""The adaptive-estimates figure draws what its axes say."""

from __future__ import annotations

import numpy as np

from missions.metrics import Telemetry
from missions.mission_file import load_mission
from missions.plots import estimate_panels


def test_the_middle_panel_is_lambda_hat_over_its_design_value():
    # GIVEN flight test 1 (rough design: J_D = 0.6 J) and estimates Λ̂ at 1.2 Λ_D, then at the
    # true J⁻¹ (Λ_D J_D/J), Θ̂ and τ̂_d arbitrary
    mission = load_mission("flight-test-1")
    lambda_d = np.array(mission.vehicle_setup().design.lambda_D)
    j_ratio = np.array(mission.vehicle_setup().design.inertia_kg_m2) / np.array(
        mission.plant_setup().vehicle.inertia_kg_m2)
    cols = {"t_s": np.array([0.0, 1.0])}
    for i in range(3):
        cols[f"theta{i + 1}_hat"] = np.array([0.1, 0.2])
        cols[f"lambda{i + 1}_hat"] = np.array([1.2, j_ratio[i]]) * lambda_d[i]
        cols[f"taud{i + 1}_hat"] = np.array([3.0, -3.0])
    # WHEN the panels are formed
    (_, theta), (label, ell), (_, taud) = estimate_panels(Telemetry(cols), mission)
    # THEN the middle one, labelled Λ̂/Λ_D, shows 1.2 and then J_D/J (0.6 here), the others as
    # logged
    assert "Λ̂ / Λ_D" in label
    np.testing.assert_allclose(np.array(ell)[:, 0], 1.2, rtol=1e-12)
    np.testing.assert_allclose(np.array(ell)[:, 1], j_ratio, rtol=1e-12)
    assert np.all(np.abs(j_ratio - 0.6) < 0.05)
    np.testing.assert_array_equal(theta[0], [0.1, 0.2])
    np.testing.assert_array_equal(taud[2], [3.0, -3.0])


def test_the_plot_workers_shares_and_the_drawers_cover_the_figures_exactly_once():
    # GIVEN the figure names the runner orders by (no matplotlib import) and the two
    # workers' shares  THEN every figure is in exactly one share and has one drawer
    from missions.plot_names import FIGURE_NAMES
    from missions.plot_process import SHARES
    from missions.plots import _DRAW

    shared = [name for share in SHARES for name in share]
    assert sorted(shared) == sorted(FIGURE_NAMES) and len(set(shared)) == len(shared)
    assert set(_DRAW) == set(FIGURE_NAMES)


def test_the_runner_process_orders_the_plots_without_importing_matplotlib():
    # GIVEN a fresh interpreter  WHEN it imports the plot workers' module and collects
    # (what the runner's main process does to start, hand over and collect the plots)
    import subprocess
    import sys

    code = ("import sys\n"
            "from missions.plot_process import PlotWorkers\n"
            "w = PlotWorkers.__new__(PlotWorkers)  # no worker processes: collect's own work\n"
            "w._threads, w._procs, w._results = [], [], []\n"
            "assert w.collect() == []\n"
            "print('matplotlib' in sys.modules, 'missions.plots' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    # THEN neither matplotlib nor the figure code was imported (about a second saved)
    assert out == ["False", "False"]
