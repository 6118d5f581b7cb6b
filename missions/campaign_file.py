"""Campaign files: TOML, validated on load; every mistake named with file, key, value and what
is allowed, before anything flies.

```toml
[campaign]
name = "robustness-200"
mission = "robustness-base"        # base mission: a file (relative to this one) or shipped name
laws = ["paper", "paper-baseline", "px4", "lee"]   # default: every law evaluate flies in memory
samples = 50                       # parameter draws; each is flown by every law
seed = 2026                        # the campaign seed: every draw comes from it alone
perturbation_t_s = 1.0             # payload, disturbance, motor-efficiency draws start here

[parameters]                       # names: missions.campaign_params.PARAMETERS
mass_kg = { dist = "uniform", min = 0.7, max = 0.9 }
motor_time_constant_s = { dist = "normal", mean = 0.05, std = 0.01, min = 0.03, max = 0.08 }
thrust_coefficient_N_s2_rad2 = { dist = "log-uniform", min = 5e-6, max = 6.2e-6 }
payload_mass_kg = { dist = "choice", values = [0.0, 0.04, 0.08] }
gyro_noise_scale = 2.0             # a number: that value in every flight

[criteria]                         # a flight meets the figures if each metric <= its limit
rise_time_s = 0.21
```

Flight k of a campaign is sample k // len(laws) flown by law k % len(laws). The checks: the
shape of every distribution (min <= max, std > 0, log-uniform min > 0 ...); every value a
distribution can reach at its ends is flown through the mission validator (so a normal mass
without bounds, which could draw a negative mass, is refused); and every sample's mission is
built and validated before the first flight.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from missions.campaign_checks import (
    CampaignError,
    Errors,
    distribution,
    get_integer,
    get_number,
    get_string,
    get_table,
)
from missions.campaign_params import (
    Distribution,
    apply_parameters,
    draw_sample,
)
from missions.metrics import PAPER
from missions.mission_file import (
    MissionError,
    mission_from_tables,
    resolve_mission_path,
)
from missions.toml_text import parse_toml, read_utf8, resolve_toml_path

# The flight's figures (one row per flight) and the paper's (``missions.metrics.PAPER``).
METRICS: tuple[tuple[str, str, str], ...] = (
    ("rms_err_deg", "deg", "worst pulse: RMS error vs q_c"),
    ("max_err_deg", "deg", "worst pulse: max error vs q_c"),
    ("mean_rms_err_deg", "deg", "mean over pulses of the RMS error vs q_c"),
    ("rise_time_s", "s", "worst 90 % rise time of the roll steps"),
    ("overshoot_pct", "%", "worst overshoot of the roll steps"),
    ("hover_tilt_deg", "deg", "mean tilt vs the reference in the 1 s before the pulses"),
    ("saturation_pct", "%", "ticks with a rotor at full command"),
    ("flight_rms_err_deg", "deg", "RMS error vs q_c over the whole flight"),
)
METRIC_NAMES = tuple(m[0] for m in METRICS)
PAPER_CRITERIA: dict[str, float] = asdict(PAPER)
MAX_SAMPLES = 1_000_000
_CAMPAIGN_KEYS = ("name", "description", "mission", "laws", "samples", "seed", "perturbation_t_s")


def flyable_laws() -> dict[str, tuple[str, bool]]:
    """The laws a campaign can fly: ``quadhil evaluate``'s registry, label -> ([controller]
    law, adaptive), those the in-memory flight core runs (a law that needs an outside
    autopilot process, e.g. a SITL build, is not flown by campaigns)."""
    from controller.core.setup import LAWS as CORE_LAWS
    from missions.evaluate_matrix import LAWS as EVALUATE_LAWS

    return {label: (law, adaptive) for label, law, adaptive in EVALUATE_LAWS if law in CORE_LAWS}


def _all_law_labels() -> list[str]:
    from missions.evaluate_matrix import LAWS as EVALUATE_LAWS

    return [label for label, _, _ in EVALUATE_LAWS]


@dataclass(frozen=True)
class Flight:
    """Flight ``index``: sample ``sample``'s parameter ``values`` flown by law ``law``;
    ``tables``: its mission as TOML tables (``mission_from_tables`` builds it)."""

    index: int
    sample: int
    law: str
    values: Mapping[str, float | int]
    tables: Mapping[str, Any] = field(repr=False)
    source: str = "<campaign>"


@dataclass(frozen=True)
class Campaign:
    """A validated campaign. ``fingerprint`` changes with anything that changes a flight
    (not with ``samples``, so a campaign can be extended, nor with the criteria)."""

    name: str
    description: str
    source: str
    mission_path: str
    base: Mapping[str, Any] = field(repr=False)
    laws: tuple[str, ...]
    samples: int
    seed: int
    perturbation_t_s: float
    distributions: Mapping[str, Distribution]
    criteria: Mapping[str, float]
    fingerprint: str
    raw_parameters: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n_flights(self) -> int:
        return self.samples * len(self.laws)

    def sample_values(self, sample: int) -> dict[str, float | int]:
        return draw_sample(self.seed, sample, self.distributions)

    def flight(self, index: int) -> Flight:
        sample, j = divmod(index, len(self.laws))
        label = self.laws[j]
        values = self.sample_values(sample)
        tables = self._tables(values, label)
        tables["mission"]["name"] = f"{self.name}-{index:05d}-{label}"
        return Flight(index, sample, label, values, tables, f"{self.source} flight {index}")

    def _tables(self, values: Mapping[str, float | int], label: str) -> dict[str, Any]:
        law, adaptive = flyable_laws()[label]
        doc = apply_parameters(self.base, values, self.perturbation_t_s)
        doc["mission"].update(link="memory", mode="lockstep")
        doc["controller"] = dict(doc.get("controller", {}), law=law, adaptive=adaptive)
        return doc


# -- loading ------------------------------------------------------------------------------
def resolve_campaign_path(name_or_path: str | Path) -> Path:
    """A campaign file, or the name of a shipped one (``missions/data/campaigns``)."""
    return resolve_toml_path(name_or_path, shipped_campaigns(), "campaign", CampaignError)


def shipped_campaigns() -> dict[str, Path]:
    folder = Path(__file__).parent / "data" / "campaigns"
    return {p.stem.replace("_", "-"): p for p in sorted(folder.glob("*.toml"))}


def load_campaign(
    name_or_path: str | Path, *, samples: int | None = None, check_samples: bool = True
) -> Campaign:
    """Read and validate a campaign (``samples`` overrides ``[campaign] samples``); with
    ``check_samples`` every sample's mission is built and validated too."""
    path = resolve_campaign_path(name_or_path)
    text = read_utf8(path, CampaignError)
    return parse_campaign(
        text, source=str(path), folder=path.parent, samples=samples, check_samples=check_samples
    )


def parse_campaign(
    text: str,
    *,
    source: str = "<campaign>",
    folder: Path | None = None,
    samples: int | None = None,
    check_samples: bool = True,
) -> Campaign:
    doc = parse_toml(text, source, CampaignError)
    err = Errors(source)
    for key in doc:
        if key not in ("campaign", "parameters", "criteria"):
            raise err.at(
                "top level", key, doc[key], "unknown table; allowed: campaign, parameters, criteria"
            )
    c = get_table(doc, "campaign", err, required=True)
    for key in c:
        if key not in _CAMPAIGN_KEYS:
            raise err.at(
                "[campaign]", key, c[key], f"unknown key; allowed: {', '.join(_CAMPAIGN_KEYS)}"
            )
    name = get_string(c, "name", err, default=Path(source).stem)
    description = get_string(c, "description", err, default="")
    if "mission" not in c:
        raise CampaignError(
            f"{source}: [campaign] missing required key mission (a mission "
            "file or a shipped mission's name)"
        )
    mission_ref = get_string(c, "mission", err)
    base_path = _base_path(mission_ref, folder, err)
    base = _base_tables(base_path, err)
    laws = _laws(c, err)
    n = samples if samples is not None else c.get("samples")
    if n is None:
        raise CampaignError(f"{source}: [campaign] missing required key samples")
    n = get_integer({"samples": n}, "samples", err, 1, MAX_SAMPLES)
    seed = get_integer(c, "seed", err, 0, 2**32 - 1, default=0)
    duration = float(base["mission"]["duration_s"])
    t_p = get_number(c, "perturbation_t_s", err, default=1.0)
    if not 0.0 <= t_p < duration:
        raise err.at(
            "[campaign]",
            "perturbation_t_s",
            t_p,
            f"allowed range [0, {duration:g}) (the base mission's duration_s)",
        )
    raw_params = get_table(doc, "parameters", err)
    distributions = {k: distribution(k, v, err) for k, v in raw_params.items()}
    criteria = dict(PAPER_CRITERIA)
    for key, value in get_table(doc, "criteria", err).items():
        if key not in METRIC_NAMES:
            raise err.at(
                "[criteria]", key, value, f"unknown metric; allowed: {', '.join(METRIC_NAMES)}"
            )
        criteria[key] = get_number({key: value}, key, err)
    fingerprint = hashlib.sha256(
        json.dumps(
            {"base": base, "laws": laws, "seed": seed, "t": t_p, "params": raw_params},
            sort_keys=True,
            default=str,
        ).encode()
    ).hexdigest()[:16]
    campaign = Campaign(
        name=name,
        description=description,
        source=source,
        mission_path=str(base_path),
        base=base,
        laws=tuple(laws),
        samples=n,
        seed=seed,
        perturbation_t_s=t_p,
        distributions=distributions,
        criteria=criteria,
        fingerprint=fingerprint,
        raw_parameters=raw_params,
    )
    _check_extremes(campaign, err)
    if check_samples:
        check_every_sample(campaign)
    return campaign


def check_every_sample(campaign: Campaign) -> None:
    """Build and validate sample k's mission for every k (value combinations a single
    parameter's check cannot see: hover thrust, inertia triangle, payload radius)."""
    for label in campaign.laws:  # each law's [controller] once
        _build(campaign, campaign._tables(campaign.sample_values(0), label), "sample 0", label)
    for sample in range(campaign.samples):
        values = campaign.sample_values(sample)
        tables = campaign._tables(values, campaign.laws[0])
        drawn = ", ".join(f"{k} = {v!r}" for k, v in values.items() if k in campaign.distributions)
        _build(campaign, tables, f"sample {sample} ({drawn})", campaign.laws[0])


def _build(campaign: Campaign, tables: Mapping[str, Any], what: str, law: str) -> None:
    try:
        mission_from_tables(tables, source=f"{campaign.source} {what}, law {law}")
    except MissionError as exc:
        raise CampaignError(f"{exc}; this sample cannot be flown: narrow [parameters]") from None


def _check_extremes(campaign: Campaign, err: Errors) -> None:
    """Each parameter alone at each end of its distribution's support through the mission
    validator (the others at the base mission's values)."""
    dists = campaign.distributions
    payload_max = dists["payload_mass_kg"].support()[1] if "payload_mass_kg" in dists else 0.0
    for key, dist in dists.items():
        raw = campaign.raw_parameters[key]
        is_position = key.startswith("payload_") and key != "payload_mass_kg"
        if is_position and payload_max <= 0.0:
            raise err.at(
                "[parameters]", key, raw, "a payload position needs payload_mass_kg above 0"
            )
        for value in dist.extremes():
            values: dict[str, float] = {key: value}
            if is_position:
                values["payload_mass_kg"] = payload_max
            what = "a draw can be"
            if not math.isfinite(value):
                what = f"without {'min' if value < 0 else 'max'} a normal distribution can draw"
            try:
                doc = apply_parameters(campaign.base, values, campaign.perturbation_t_s)
                mission_from_tables(doc, source=campaign.source)
            except (MissionError, ValueError, OverflowError) as exc:
                reason = str(exc).split(": ", 1)[-1]  # the validator's rule, not its source
                raise err.at(
                    "[parameters]", key, raw, f"{what} {value!r}, which a flight refuses ({reason})"
                ) from None


def _base_path(ref: str, folder: Path | None, err: Errors) -> Path:
    if folder is not None and (folder / ref).is_file():
        return folder / ref
    try:
        return resolve_mission_path(ref)
    except MissionError as exc:
        raise err.at("[campaign]", "mission", ref, str(exc).split(": ", 1)[-1]) from None


def _base_tables(path: Path, err: Errors) -> dict[str, Any]:
    """The base mission's tables, validated as a mission; it must fly roll pulses (the
    metrics are theirs) and leave the law and the adaptation to the campaign."""
    try:
        doc = parse_toml(read_utf8(path, MissionError), str(path), MissionError)
        mission_from_tables(doc, source=str(path))
    except MissionError as exc:
        raise err.at("[campaign]", "mission", str(path), f"not a valid mission: {exc}") from None
    events = doc.get("event", [])
    if not any(e.get("action") == "roll_pulses" for e in events):
        raise err.at(
            "[campaign]",
            "mission",
            str(path),
            "the base mission needs a roll_pulses event (the metrics are the pulses')",
        )
    for key in ("law", "adaptive"):
        if key in doc.get("controller", {}):
            raise err.at(
                "[campaign]",
                "mission",
                str(path),
                f"the base mission sets [controller] {key}; the campaign's laws set it",
            )
    if any(e.get("action") == "adaptation" for e in events):
        raise err.at(
            "[campaign]",
            "mission",
            str(path),
            "the base mission switches the adaptation; the campaign's laws set it",
        )
    doc.setdefault("mission", {})
    return doc


def _laws(c: Mapping[str, Any], err: Errors) -> list[str]:
    flyable = flyable_laws()
    laws = c.get("laws", list(flyable))
    if not isinstance(laws, list) or not laws or not all(isinstance(x, str) for x in laws):
        raise err.at("[campaign]", "laws", laws, "must be a non-empty list of law names")
    for law in laws:
        if law not in flyable:
            known = _all_law_labels()
            why = (
                "needs an outside autopilot process; campaigns fly the in-memory laws"
                if law in known
                else "unknown law"
            )
            raise err.at(
                "[campaign]",
                "laws",
                laws,
                f"{law!r}: {why}; allowed: {', '.join(map(repr, flyable))}",
            )
    if len(set(laws)) != len(laws):
        raise err.at("[campaign]", "laws", laws, "a law is listed twice")
    return laws
