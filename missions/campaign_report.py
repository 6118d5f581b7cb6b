"""A campaign's report from its ``flights.csv``: ``report.md``, ``report.json``, ``plots/``,
``worst/``.

* per law: the flights, those that failed (status not ok), and the share that meets the
  paper's figures (every criterion of the campaign, each metric <= its limit), also per
  criterion;
* the distribution of each metric: one CDF figure per metric, a curve per law
  (``plots/cdf_<metric>.png``), and median / 90th percentile / worst in the tables;
* the worst flights of each law (failed first, then most criteria missed, then the largest
  pulse error) with their parameters, a mission file that re-flies each alone
  (``worst/flight-NNNNN.toml``, the campaign's flight as run) and its ``quadhil run`` command;
* sensitivity: Spearman's rank correlation of each parameter with each metric, per law, over
  the flights that flew (``plots/sensitivity.png``, and the strongest pairs in the text).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from missions.campaign_file import METRICS, Campaign
from missions.campaign_store import RESULTS_FILE, parameter_columns, read_rows

WORST_PER_LAW = 3
STRONGEST_PAIRS = 3


def meets(row: Mapping[str, Any], criteria: Mapping[str, float]) -> dict[str, bool]:
    """Criterion -> met, for one row (a failed flight meets none)."""
    ok = row.get("status") == "ok"
    return {k: ok and row.get(k) is not None and row[k] <= limit for k, limit in criteria.items()}


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (average ranks for ties); None if either is constant."""
    if len(x) < 3:
        return None
    rx, ry = _ranks(np.asarray(x, float)), _ranks(np.asarray(y, float))
    if rx.std() == 0.0 or ry.std() == 0.0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def _ranks(x: np.ndarray) -> np.ndarray:
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    last = np.cumsum(counts)
    return (last - (counts + 1) / 2.0)[inverse]


def summarize(campaign: Campaign, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The report's figures (JSON-ready) from the rows."""
    params = parameter_columns(campaign)
    laws: dict[str, Any] = {}
    for law in campaign.laws:
        mine = [r for r in rows if r["law"] == law]
        met = [meets(r, campaign.criteria) for r in mine]
        flew = [r for r in mine if r["status"] == "ok"]
        stats = {}
        for name, _, _ in METRICS:
            v = np.array([r[name] for r in flew if r.get(name) is not None], float)
            stats[name] = (
                {
                    "median": float(np.median(v)),
                    "p90": float(np.percentile(v, 90)),
                    "worst": float(v.max()),
                    "n": len(v),
                }
                if len(v)
                else {"median": None, "p90": None, "worst": None, "n": 0}
            )
        sens = {}
        for p in params:
            sens[p] = {}
            for name, _, _ in METRICS:
                pairs = [(r[p], r[name]) for r in flew if r.get(name) is not None]
                rho = spearman([a for a, _ in pairs], [b for _, b in pairs]) if pairs else None
                sens[p][name] = rho
        laws[law] = {
            "flights": len(mine),
            "failed": sum(r["status"] != "ok" for r in mine),
            "meets_all": sum(all(m.values()) for m in met),
            "meets_all_share": _share(sum(all(m.values()) for m in met), len(mine)),
            "meets": {k: _share(sum(m[k] for m in met), len(mine)) for k in campaign.criteria},
            "metrics": stats,
            "sensitivity": sens,
            "worst": [r["flight"] for r in _worst(mine, campaign.criteria)[:WORST_PER_LAW]],
        }
    return {
        "campaign": {
            "name": campaign.name,
            "description": campaign.description,
            "fingerprint": campaign.fingerprint,
            "flights": campaign.n_flights,
            "samples": campaign.samples,
            "laws": list(campaign.laws),
            "seed": campaign.seed,
            "mission": campaign.mission_path,
            "criteria": dict(campaign.criteria),
            "parameters": dict(campaign.raw_parameters),
        },
        "laws": laws,
    }


def _share(n: int, total: int) -> float | None:
    return n / total if total else None


def _worst(rows: Sequence[Mapping[str, Any]], criteria: Mapping[str, float]) -> list:
    def badness(r):
        missed = sum(not v for v in meets(r, criteria).values())
        return (r["status"] == "ok", -missed, -(r.get("max_err_deg") or math.inf))

    return sorted(rows, key=badness)


def write_report(campaign: Campaign, out: Path, run: Any = None) -> dict[str, Any]:
    """Write report.md, report.json, plots/ and worst/ of ``out``; returns the JSON."""
    from missions.campaign_file import CampaignError
    from missions.toml_text import tables_to_toml

    path = out / RESULTS_FILE
    if not path.exists():
        raise CampaignError(f"{path}: no results yet (fly the campaign first)")
    rows = sorted(read_rows(path).values(), key=lambda r: r["flight"])
    if not rows:
        raise CampaignError(f"{path}: no flight in it yet")
    report = summarize(campaign, rows)
    report["flights_on_disk"] = len(rows)
    if run is not None:
        report["throughput"] = {
            "flown": run.flown,
            "resumed": run.resumed,
            "wall_s": run.wall_s,
            "flights_per_min": run.flights_per_min,
            "engine": getattr(run, "engine", None),
        }
    worst_dir = out / "worst"
    worst_dir.mkdir(exist_ok=True)
    by_index = {r["flight"]: r for r in rows}
    report["worst"] = {}
    for law, entry in report["laws"].items():
        listed = []
        for k in entry["worst"]:
            flight = campaign.flight(k)
            file = worst_dir / f"flight-{k:05d}.toml"
            note = f"flight {k} of campaign {campaign.name} ({campaign.source}), law {flight.law}"
            file.write_text(tables_to_toml(flight.tables, note), encoding="utf-8")
            r = by_index[k]
            listed.append(
                {
                    "flight": k,
                    "status": r["status"],
                    "message": r["message"],
                    "metrics": {m: r.get(m) for m, _, _ in METRICS},
                    "parameters": {p: r.get(p) for p in parameter_columns(campaign)},
                    "mission_file": str(file),
                    "command": f"quadhil run {file} --out {worst_dir / f'flight-{k:05d}'}",
                }
            )
        report["worst"][law] = listed
    report["plots"] = _plots(campaign, rows, report, out / "plots")
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    (out / "report.md").write_text(markdown(report), encoding="utf-8")
    return report


def _f(v: Any, fmt: str = "{:.3g}") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def markdown(report: Mapping[str, Any]) -> str:
    c = report["campaign"]
    crit = ", ".join(f"{k} <= {v:g}" for k, v in c["criteria"].items())
    lines = [
        f"# Campaign {c['name']}",
        "",
        f"{c['description']}",
        "",
        f"{report['flights_on_disk']}/{c['flights']} flights ({c['samples']} samples x "
        f"{len(c['laws'])} laws), campaign seed {c['seed']}, base mission {c['mission']}. "
        f"A flight meets the paper's figures when it flew (status ok) and {crit}.",
        "",
        "| law | flights | failed | meets all | " + " | ".join(c["criteria"]) + " |",
        "|---|---:|---:|---:|" + "---:|" * len(c["criteria"]),
    ]
    for law, e in report["laws"].items():
        per = " | ".join(_f(e["meets"][k], "{:.0%}") for k in c["criteria"])
        lines.append(
            f"| {law} | {e['flights']} | {e['failed']} | {_f(e['meets_all_share'], '{:.0%}')} "
            f"| {per} |"
        )
    lines += ["", "Median / 90th percentile / worst of each metric over the flights that flew:", ""]
    lines.append("| metric | " + " | ".join(report["laws"]) + " |")
    lines.append("|---|" + "---:|" * len(report["laws"]))
    for name, unit, meaning in METRICS:
        cells = [
            " / ".join(_f(e["metrics"][name][q]) for q in ("median", "p90", "worst"))
            for e in report["laws"].values()
        ]
        lines.append(f"| {name} [{unit}] ({meaning}) | " + " | ".join(cells) + " |")
    lines += ["", "## Sensitivity (Spearman rank correlation, |rho| largest first)", ""]
    for law, e in report["laws"].items():
        pairs = [
            (rho, p, m)
            for p, d in e["sensitivity"].items()
            for m, rho in d.items()
            if rho is not None and m in c["criteria"]
        ]
        pairs.sort(key=lambda t: -abs(t[0]))
        text = "; ".join(f"{p} -> {m}: {rho:+.2f}" for rho, p, m in pairs[:STRONGEST_PAIRS])
        lines.append(f"* {law}: {text or '-'}")
    lines += ["", "## Worst flights (re-fly one alone with its command)", ""]
    for law, listed in report["worst"].items():
        for w in listed:
            m = w["metrics"]
            params = ", ".join(
                f"{k} = {v}" if isinstance(v, int) else f"{k} = {_f(v, '{:.4g}')}"
                for k, v in w["parameters"].items()
            )
            status = w["status"] + (f" ({w['message']})" if w["message"] else "")
            lines += [
                f"* **{law}, flight {w['flight']}**: {status}; max err {_f(m['max_err_deg'])}°, "
                f"rise {_f(m['rise_time_s'])} s, overshoot {_f(m['overshoot_pct'])} %, hover "
                f"tilt {_f(m['hover_tilt_deg'])}°. {params}",
                f"  `{w['command']}`",
            ]
    if "throughput" in report:
        t = report["throughput"]
        lines += [
            "",
            f"Flown here: {t['flown']} flights in {t['wall_s']:.0f} s, "
            f"{_f(t['flights_per_min'], '{:.1f}')} flights/min ({t['resumed']} on disk "
            "before).",
        ]
    lines += ["", "Figures: " + ", ".join(Path(p).name for p in report["plots"]), ""]
    return "\n".join(lines)


def _plots(campaign: Campaign, rows, report: Mapping[str, Any], folder: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, unit, meaning in METRICS:
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for law in campaign.laws:
            v = np.sort(
                [
                    r[name]
                    for r in rows
                    if r["law"] == law and r["status"] == "ok" and r.get(name) is not None
                ]
            )
            if len(v):
                ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", label=law)
        if name in campaign.criteria:
            ax.axvline(campaign.criteria[name], color="0.3", ls="--", lw=1, label="criterion")
        ax.set_xlabel(f"{name} [{unit}]")
        ax.set_ylabel("share of flights")
        ax.set_title(f"{campaign.name}: {meaning}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = folder / f"cdf_{name}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(str(path))
    params = list(parameter_columns(campaign))
    names = [m for m, _, _ in METRICS]
    laws = list(report["laws"])
    fig, axes = plt.subplots(
        1,
        len(laws),
        figsize=(3.2 * len(laws) + 1.5, 0.32 * len(params) + 2.2),
        squeeze=False,
        sharey=True,
    )
    for ax, law in zip(axes[0], laws):
        sens = report["laws"][law]["sensitivity"]
        grid = np.array(
            [[np.nan if sens[p][m] is None else sens[p][m] for m in names] for p in params]
        )
        im = ax.imshow(grid, cmap="coolwarm", vmin=-1, vmax=1, aspect="auto")
        ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
        ax.set_yticks(range(len(params)), params, fontsize=7)
        ax.set_title(law, fontsize=9)
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8, label="Spearman rho")
    path = folder / "sensitivity.png"
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    paths.append(str(path))
    return paths
