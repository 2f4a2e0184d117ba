"""The stress axes: what each is (magnitude ↔ its `mjgait simulate` flag's value, its default
ladder), which a campaign searches, and what `--require` asks of their boundaries.

A magnitude a ≥ 0 of an axis maps to the value of its flag (Axis.value, and back by
Axis.magnitude); each axis has a ladder a0·2^j up to `top`, bisected to `resolution` (stress.py).
`mjgait stress` searches DEFAULT unless the config's stress.axes or --axes names others. Each axis
has two boundaries, one per verdict (VERDICTS: metrics.survival's survived and regulated);
`--require AXIS=VALUE` gates the first, `AXIS:regulated=VALUE` the second.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from mjgait.config import ConfigError

VERDICTS = ("survived", "regulated")  # metrics.survival's; `--require` gates the first by default


@dataclass(frozen=True)
class Axis:
    """One kind of disturbance: magnitude a ≥ 0 ↦ the flag's value, searched on a0·2^j ≤ top."""

    flag: str  # the `mjgait simulate` flag that reproduces a case
    unit: str
    first: float  # a0
    top: float  # largest magnitude tried
    resolution: float  # the search stops when failed − survived ≤ it (quick: × quick_coarser;
    #                    a whole-number axis, physics steps of delay, × quick_coarser / 2)
    whole: bool = False  # magnitudes are whole numbers (physics steps of delay)

    def value(self, name: str, a: float, mu0: float, dt: float) -> float:
        """The flag's value at magnitude a (encoder: 0, exact, at a = 0)."""
        if name == "encoder":
            return float(round(2 * np.pi / a)) if a else 0.0
        return {"push_forward": a, "push_backward": -a, "mu": mu0 - a, "trunk_mass": 1.0 + a,
                "step_down": -a, "step_up": a, "delay": a * dt, "basin": a, "rough": a,
                "slope_up": a, "slope_down": -a, "payload": a, "noise": a, "model": a,
                "period": a * dt}[name]

    def magnitude(self, name: str, v: float, mu0: float, dt: float) -> float:
        """The magnitude a of the flag's value v, the inverse of `value`; a backward push, a
        step down or a downhill slope may be given by its size (30 for −30)."""
        if name == "encoder":
            return 2 * np.pi / v if v else np.inf
        return {"push_forward": v, "push_backward": abs(v), "mu": mu0 - v, "trunk_mass": v - 1.0,
                "step_down": abs(v), "step_up": v, "delay": v / dt, "basin": v, "rough": v,
                "slope_up": v, "slope_down": abs(v), "payload": v, "noise": v, "model": v,
                "period": v / dt}[name]


AXES = {
    "push_forward": Axis("--push", "N·s", 2.5, 80.0, 0.5),
    "push_backward": Axis("--push", "N·s", 2.5, 80.0, 0.5),
    "mu": Axis("--mu", "", 0.05, 0.65, 0.01),  # magnitude μ0 − μ; top keeps μ ≥ 0.05 at μ0 0.7
    "trunk_mass": Axis("--mass-scale", "× trunk mass", 0.125, 4.0, 0.02),
    "step_down": Axis("--step-height", "m", 0.01, 0.32, 0.002),
    "step_up": Axis("--step-height", "m", 0.0025, 0.08, 0.001),
    "delay": Axis("--delay", "s", 1, 128, 1, whole=True),  # physics steps
    "basin": Axis("--basin", "rad and rad/s", 0.025, 0.8, 0.005),
    "rough": Axis("--rough", "m", 0.0025, 0.08, 0.001),
    "slope_up": Axis("--slope", "°", 0.05, 16.0, 0.01),
    "slope_down": Axis("--slope", "°", 0.05, 16.0, 0.01),
    "payload": Axis("--payload", "kg", 0.125, 32.0, 0.05),  # at the trunk's top
    "noise": Axis("--noise", "rad", 0.0005, 0.064, 0.0001),
    "model": Axis("--model", "± of each figure", 0.0125, 0.8, 0.005),  # each seed a new draw
    "period": Axis("--period", "s", 1, 128, 1, whole=True),  # physics steps a sample
    "encoder": Axis("--encoder", "counts a revolution", 2 * np.pi / 2**20, 2 * np.pi / 2**4,
                    1e-5),  # magnitude: the count's angle [rad], 2π / counts
}
DEFAULT = ("push_forward", "push_backward", "mu", "trunk_mass", "step_down", "step_up", "delay",
           "basin")  # searched unless the config's stress.axes or --axes names others
FLAGS = {"push_forward": "push", "push_backward": "push", "mu": "mu", "trunk_mass": "mass_scale",
          "step_down": "step_height", "step_up": "step_height", "delay": "delay",
          "slope_up": "slope", "slope_down": "slope", "payload": "payload",
          "period": "period"}  # one-case axes (encoder's counts are whole: stress.py)
SEEDED = ("rough", "noise", "model")  # axes walked on stress.samples seeds, passing by
#                                        stress.share
GROUPS = {"push": ("push_forward", "push_backward"), "step": ("step_down", "step_up"),
          "slope": ("slope_up", "slope_down")}  # --axes names for both directions of a flag


def searched(settings, names=None) -> dict[str, Axis]:
    """The axes a campaign searches: `names` (--axes: a list or "a,b,c", a GROUPS name for its
    axes), else the config's stress.axes, else DEFAULT; each on the config's ladder where
    stress.axes gives one, else on AXES's. A name that is no axis, or one given twice, is one
    ConfigError."""
    ladders = {a.name: a for a in settings.axes}
    if names is None:
        names = list(ladders) or list(DEFAULT)
    elif isinstance(names, str):
        names = [n.strip() for n in names.split(",")]
    names = [a for n in names for a in GROUPS.get(n, (n,))]
    for n in names:
        if n not in AXES:
            raise ConfigError(f"--axes {n!r}: no such axis (the axes are {', '.join(AXES)}; "
                              f"{', '.join(GROUPS)} name both directions)")
    if not names or len(set(names)) < len(names):
        raise ConfigError(f"--axes {','.join(names)!r}: name each axis once, at least one")
    out = {}
    for n in names:
        a = ladders.get(n)
        out[n] = AXES[n] if a is None else dataclasses.replace(
            AXES[n], first=a.first, top=a.top, resolution=a.resolution)
    return out


def requirements(spec, mu0: float, dt: float, axes=AXES) -> dict[str, float]:
    """`--require AXIS=VALUE …` (or a mapping AXIS: VALUE) → {AXIS or AXIS:regulated: the
    magnitude it must pass}, VALUE in the flag's unit as stress.yaml's boundaries print it;
    AXIS=VALUE (or AXIS:survived=VALUE) gates `survived`, AXIS:regulated=VALUE `regulated`. Bad
    input is one ConfigError naming the entry."""
    items = list(spec.items()) if isinstance(spec, dict) else [_pair(e) for e in spec]
    out = {}
    for entry, value in items:
        name, _, verdict = str(entry).partition(":")
        if name not in axes:
            raise ConfigError(f"--require {entry}={value}: no axis {name!r} in this campaign; "
                              f"its axes are {', '.join(axes)}")
        if verdict not in ("", *VERDICTS):
            raise ConfigError(f"--require {entry}={value}: {verdict!r} is no verdict; AXIS=VALUE "
                              f"gates survived, AXIS:regulated=VALUE regulated")
        try:
            a = AXES[name].magnitude(name, float(value), mu0, dt)
        except (TypeError, ValueError):
            a = float("nan")
        if not np.isfinite(a) or a <= 0:
            raise ConfigError(f"--require {entry}={value}: not a disturbance of that axis "
                              f"(a finite {AXES[name].unit or 'value'} beyond the undisturbed "
                              f"{AXES[name].value(name, 0.0, mu0, dt):g})")
        key = name if verdict in ("", "survived") else f"{name}:{verdict}"
        if key in out:
            raise ConfigError(f"--require {key}: given twice")
        out[key] = float(a)
    return out


def _pair(entry) -> tuple[str, str]:
    """AXIS=VALUE → (AXIS, VALUE)."""
    name, sep, value = str(entry).partition("=")
    if not sep:
        raise ConfigError(f"--require {entry!r}: expected AXIS=VALUE, e.g. push_forward=13")
    return name.strip(), value.strip()


def shortfalls(data: dict, required: dict[str, float], mu0: float, dt: float) -> dict[str, str]:
    """The requirements (`requirements`' keys) whose boundary falls short, each with both
    figures. An axis whose smallest probe already failed (its boundary None) falls short of any
    requirement."""
    out = {}
    for key, a in required.items():
        name, _, verdict = key.partition(":")
        entry = data["axes"][name]
        got = entry[verdict or "survived"]
        got_a = 0.0 if got is None else AXES[name].magnitude(name, got, mu0, dt)
        if got_a < a * (1 - 1e-9):
            want = AXES[name].value(name, a, mu0, dt)
            out[key] = (f"{verdict or 'survived'} {'nothing' if got is None else format(got, '.4g')}"
                        f", required {want:.4g} {entry['unit']}".rstrip())
    return out
