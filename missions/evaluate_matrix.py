"""The matrix of ``quadhil evaluate`` (``missions.evaluate``): the laws by label, the
scenarios (mission tables added to the common flight), and the mission text of each cell.
"""

from __future__ import annotations

from dataclasses import dataclass

LAWS: tuple[tuple[str, str, bool], ...] = (
    # (label, [controller] law, adaptive)
    ("paper", "paper", True),
    ("paper-baseline", "paper", False),
    ("px4", "px4", False),
    ("lee", "lee", False),
)
# labels flown by a real autopilot's SITL on our plant: label -> (the runner's autopilot
# name, the RunOptions field that names its build)
AUTOPILOT_LAWS: dict[str, tuple[str, str]] = {
    "px4-sitl": ("px4", "px4_build"),
    "ardupilot-sitl": ("ardupilot", "ardupilot_build"),
}
DEFAULT_LAWS = tuple(label for label, _, _ in LAWS)
ALL_LAWS = (*DEFAULT_LAWS, *AUTOPILOT_LAWS)
J = (6.5e-3, 6.5e-3, 1.2e-2)


@dataclass(frozen=True)
class Scenario:
    """One row of the matrix: mission tables added to the common flight."""

    name: str
    title: str
    mismatch: bool  # a model mismatch (the comparison the issue asks for)
    vehicle: str = ""
    sensors: str = ""
    design: str = ""
    events: str = ""
    seed: int = 11


def _vec(v: tuple[float, ...]) -> str:
    return "[" + ", ".join(repr(x) for x in v) + "]"


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("nominal", "design = plant", False, seed=11),
    Scenario(
        "rough",
        "J_D = 0.6 J, design c_f = 1.3 x true",
        True,
        design=f"inertia_kg_m2 = {_vec(tuple(0.6 * j for j in J))}\n"
        "thrust_coefficient_N_s2 = 7.241e-6\n",
        seed=12,
    ),
    Scenario(
        "payload",
        "80 g at the front-right arm tip from 1 s",
        True,
        events='[[event]]\nt_s = 1.0\naction = "attach_payload"\nmass_kg = 0.08\n'
        "position_m = [0.1237, 0.1237, 0.0]\n",
        seed=13,
    ),
    Scenario(
        "inertia",
        "true inertia 1.5 x design",
        True,
        vehicle=f"inertia_kg_m2 = {_vec(tuple(1.5 * j for j in J))}\n",
        seed=14,
    ),
    Scenario(
        "motor-lag",
        "true motor lag 80 ms, design 50 ms",
        True,
        vehicle="motor_time_constant_s = 0.08\n",
        seed=15,
    ),
    Scenario(
        "gyro-noise",
        "gyro noise 3 x (2.1e-4 rad/s/sqrt(Hz))",
        False,
        sensors="gyro_noise_density_rad_s_sqrtHz = 2.1e-4\n",
        seed=16,
    ),
    Scenario(
        "disturbance",
        "0.05 N m roll torque step from 1 s",
        False,
        events='[[event]]\nt_s = 1.0\naction = "disturbance"\n'
        "torque_N_m = [0.05, 0.0, 0.0]\nduration_s = 9.0\n",
        seed=17,
    ),
)
FLIGHT_S = 10.0
PULSES_T_S = 4.0


def label(law: str, adaptive: bool) -> str:
    return f"{law}-baseline" if law == "paper" and not adaptive else law


def mission_text(scenario: Scenario, law: str, adaptive: bool) -> str:
    """The mission of one cell of the matrix."""
    parts = [
        f'[mission]\nname = "{scenario.name}-{label(law, adaptive)}"\n'
        f'description = "{scenario.title}"\nduration_s = {FLIGHT_S}\nseed = {scenario.seed}\n'
        'mode = "lockstep"\nlink = "memory"\nstart = "hover"\nstart_height_m = 1.5\n',
    ]
    if scenario.vehicle:
        parts.append("[vehicle]\n" + scenario.vehicle)
    if scenario.sensors:
        parts.append("[sensors]\n" + scenario.sensors)
    if scenario.design:
        parts.append("[design]\n" + scenario.design)
    parts.append(f'[controller]\nlaw = "{law}"\nadaptive = {"true" if adaptive else "false"}\n')
    if scenario.events:
        parts.append(scenario.events)
    parts.append(
        f'[[event]]\nt_s = {PULSES_T_S}\naction = "roll_pulses"\namplitude_deg = 20.0\n'
        "width_s = 0.35\ncount = 4\ngap_s = 0.8\nalternate = true\n"
    )
    return "\n".join(parts)
