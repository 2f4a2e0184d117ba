"""Gaits over speeds by continuation: one problem at many speeds, each solved from its neighbour.

The anchor (the speed nearest the config's own) runs the config's stages, exactly as
`mjgait optimise` would at that speed. From it the sweep walks up, then down; every other speed is
level 2 alone (`optimise.refine`, in the Gauss–Newton scaling of J) from a secant predictor,
x(v) ≈ x(u) + (v − u)/(u − w)·(x(u) − x(w)) for its two solved neighbours u, w on the same side
(the neighbour itself when only one is solved). The decision vector's knots are in s = t/T, so the
shape carries over between speeds. A speed whose solve fails is reported and never used as a
start; the walk goes on from the last good neighbour.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass

import numpy as np

from mjgait.design import optimise as op
from mjgait.config import Config
from mjgait.errors import MjgaitError


@dataclass(frozen=True)
class Solved:
    """One speed of a sweep: its config, the optimiser's result (None if it raised), where its
    start came from, and why it failed ("" if it did not)."""

    speed: float  # m/s
    config: Config
    result: op.OptimiseResult | None
    origin: str
    error: str


def at_speed(config: Config, speed: float) -> Config:
    """`config` with problem.speed = speed (the step length and everything else kept)."""
    return dataclasses.replace(config, problem=dataclasses.replace(config.problem, speed=speed))


def speeds(lo: float, hi: float, n: int) -> tuple[float, ...]:
    """n speeds evenly from lo to hi [m/s], rounded to 1 µm/s (so 0.1 steps print as such)."""
    return tuple(round(float(v), 6) for v in np.linspace(lo, hi, n))


def order(values: tuple[float, ...], anchor: float) -> list[int]:
    """Indices of `values` (increasing) in solving order: the one nearest `anchor`, then upward,
    then downward."""
    first = int(np.argmin([abs(v - anchor) for v in values]))
    return [first, *range(first + 1, len(values)), *range(first - 1, -1, -1)]


def predictor(v: float, solved: dict[float, np.ndarray]) -> tuple[np.ndarray, str]:
    """The start for speed v from the solved speeds nearest it (module docstring) and its name."""
    near = sorted(solved, key=lambda u: abs(u - v))
    u = near[0]
    same_side = [w for w in near[1:] if (u - w) * (v - u) > 0]
    if not same_side:
        return solved[u], f"warm start from {u:g} m/s"
    w = min(same_side, key=lambda w: abs(w - u))
    x = solved[u] + (v - u) / (u - w) * (solved[u] - solved[w])
    return x, f"warm start from {u:g} m/s, secant predictor through {w:g} m/s"


def sweep(config: Config, values: tuple[float, ...], progress: bool = True) -> list[Solved]:
    """Every speed of `values` solved (module docstring), in the order of `values`."""
    out: dict[int, Solved] = {}
    good: dict[float, np.ndarray] = {}
    for i in order(values, config.problem.speed):
        v = values[i]
        at = at_speed(config, v)
        if progress:
            print(f"library: {v:g} m/s ({len(out) + 1}/{len(values)})", file=sys.stderr,
                  flush=True)
        if good:
            x0, origin = predictor(v, good)
        else:
            x0, origin = None, "the config's stages (the anchor)"
        try:
            result = op.optimise(at) if x0 is None else op.refine(at, x0, origin=origin)
        except MjgaitError:  # bad input is one error for the whole library, not a failed speed
            raise
        except (ArithmeticError, RuntimeError, ValueError) as err:
            out[i] = Solved(v, at, None, origin, f"optimiser failed: {err}")
            continue
        error = "" if result.max_violation <= 1.0 else (
            f"no feasible gait: worst grid violation {result.max_violation:.3g} tolerances")
        if not error:
            good[v] = result.x
        out[i] = Solved(v, at, result, origin, error)
    return [out[i] for i in range(len(values))]
