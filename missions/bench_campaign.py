"""Campaign throughput for ``quadhil bench``: flights per minute of the same flights on one and
two Dask workers (a ``distributed.LocalCluster`` of worker processes, one thread each) and on
the local engine (two processes), measured side by side in one run.

The flights are the first samples of the shipped ``robustness-200`` (5.2 s each, the four laws).
Dask workers are started and have imported the flight code before the clock starts (a cluster
outlives a campaign); the local engine's time includes starting its processes (it starts them
per campaign). The load average at the start is reported beside the figures, because the
2-worker / 1-worker ratio is only meaningful on cores nobody else is using.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from missions.campaign_engine import run_campaign
from missions.campaign_file import load_campaign
from missions.campaign_pools import DaskEngine, LocalEngine, local_dask_cluster


def _warm() -> None:
    import missions.runner  # noqa: F401  (the flight's imports: pybullet, the flight core)
    import plant.process.simulator_link  # noqa: F401


def _dask_rate(campaign, n_workers: int, out: Path) -> float:
    with local_dask_cluster(n_workers) as client:
        client.run(_warm)
        run = run_campaign(campaign, out, DaskEngine(client=client), progress=None)
    return run.flown / run.wall_s * 60.0


def run(quick: bool = False) -> dict[str, float]:
    campaign = load_campaign("robustness-200", samples=2 if quick else 4)
    figures: dict[str, float] = {"campaign_bench_flights": float(campaign.n_flights)}
    figures["campaign_loadavg_1min_at_start"] = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="quadhil-bench-campaign-") as tmp:
        root = Path(tmp)
        one = _dask_rate(campaign, 1, root / "dask1")
        two = _dask_rate(campaign, 2, root / "dask2")
        t0 = time.perf_counter()
        local = run_campaign(campaign, root / "local", LocalEngine(2), progress=None)
        local_rate = local.flown / (time.perf_counter() - t0) * 60.0
    figures["campaign_dask1_flights_per_min"] = one
    figures["campaign_dask2_flights_per_min"] = two
    figures["campaign_local2_flights_per_min"] = local_rate
    figures["campaign_dask2_over_dask1"] = two / one
    figures["campaign_loadavg_1min_at_end"] = os.getloadavg()[0]
    return figures
