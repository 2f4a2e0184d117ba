"""Many walkers: the campaign engine's walks, one after another through the compiled loop.

One gait and config, N cases (a disturbance and a perturbation each); each walker has its own
MuJoCo model (its floor, friction, trunk) and data. With the loop compiled (engine.py) a walker
costs about what MuJoCo does, so walking them in lockstep (issue 8's batched controller) no longer
pays: a walker's result is simulate.simulate's bit for bit, whatever walks beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

from mjgait.sim import disturb
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.config import Config
from mjgait.design.gait import Gait


@dataclass(frozen=True)
class Walk:
    """One walker of a batch."""

    disturbance: disturb.Disturbance = disturb.NONE
    perturb: float = 0.0
    steps: int | None = None  # heel strikes; None: walk's `steps`


def walk(config: Config, gait: Gait, walks: list[Walk], steps: int | None = None,
         clock: str | None = None, model: md.Model | None = None) -> list[sm.SimResult]:
    """simulate.simulate of each walk, in order, `steps` heel strikes unless the walk gives its
    own (None: the config's). `model`: the analytic model of config.robot, if the caller has
    built it."""
    model = model or md.build(config.robot)
    return [sm.simulate(config, gait, steps=steps if w.steps is None else w.steps,
                        perturb=w.perturb, clock=clock, progress=False,
                        disturbance=w.disturbance, model=model) for w in walks]
