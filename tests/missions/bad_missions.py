"""One invalid mission per kind of mistake: (file text, words its error must contain)."""


def _with(mission_lines: str = "", extra: str = "") -> str:
    return f"[mission]\nduration_s = 10.0\n{mission_lines}\n{extra}"


# one entry per kind of mistake: (the file, words the message must contain)
BAD = {
    "not TOML": ("[mission\nduration_s = 1", ["not valid TOML"]),
    "repeated key": (
        _with("seed = 1\nseed = 2"), ["not valid TOML", "line 4", "seed", "[mission]", "twice"]
    ),
    "unknown key": (_with("speed = 3"), ["[mission]", "speed", "unknown key", "duration_s"]),
    "wrong type": (_with('seed = "seven"'), ["seed", "'seven'", "whole number"]),
    "out of range": (_with("start_height_m = 250.0"), ["start_height_m", "250.0", "100"]),
    "unknown choice": (_with('link = "carrier-pigeon"'), ["link", "carrier-pigeon", "'udp'"]),
    "unknown action": (
        _with(extra='[[event]]\nt_s = 1.0\naction = "barrel_roll"'),
        ["event 1", "barrel_roll", "unknown action", "roll_pulses"],
    ),
    "out of order": (
        _with(
            extra='[[event]]\nt_s = 3.0\naction = "adaptation"\nenabled = true'
            '\n[[event]]\nt_s = 2.0\naction = "adaptation"\nenabled = false'
        ),
        ["event 2", "t_s = 2.0", "time order", "3.0"],
    ),
    "after the end": (
        _with(
            extra='[[event]]\nt_s = 9.0\naction = "roll_pulses"\n'
            "amplitude_deg = 20.0\nwidth_s = 0.35\ncount = 3\ngap_s = 1.0"
        ),
        ["event 1", "after the end", "duration_s = 10.0"],
    ),
    "payload outside the frame": (
        _with(
            extra="[[event]]\nt_s = 1.0\naction = "
            '"attach_payload"\nmass_kg = 0.08\n'
            "position_m = [0.5, 0.0, 0.0]"
        ),
        ["event 1", "position_m", "[0.5, 0.0, 0.0]", "airframe"],
    ),
    "link the mode cannot use": (
        _with('mode = "realtime"\nlink = "memory"'),
        ['link = "memory"', "realtime", "lockstep"],
    ),
    "unknown parameter": (
        _with(extra="[controller]\natt_kp = 3.0"),
        ["[controller]", "att_kp", "unknown parameter", "att_kq"],
    ),
    "parameter out of range": (
        _with(extra="[controller]\natt_kq = -5.0"),
        ["[controller]", "att_kq", "-5.0", "range"],
    ),
    "bad vehicle value": (
        _with(extra="[vehicle]\nmass_kg = -1.0"),
        ["[vehicle]", "mass_kg", "-1.0"],
    ),
    "missing key": (
        _with(extra='[[event]]\nt_s = 1.0\naction = "height"'),
        ["event 1", "missing required key height_m"],
    ),
}
