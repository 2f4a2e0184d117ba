"""Free-boundary J over speeds, by continuation:
`python benchmarks/free_speed_sweep.py [DEGREE] [FOOT_RADIUS]`.

L = 0.5 m, v = 0.5 … 1.4 m/s, `rabbit-free` at DEGREE (default 6), its feet of FOOT_RADIUS m
(default the config's 2 mm; 1e-6 gives the point feet of J*'s problem). The first speed (1.0 m/s) is
solved with both levels; every other speed is level 2 alone (`optimise.refine`) warm-started from
its neighbour's optimum, walking out from 1.0 m/s. Prints J against issue 9's free-trajectory
reference J* (issue 10's target: J ≤ 1.03 J* at degree 6), the dense constraint check and wall
times.
"""

from __future__ import annotations

import dataclasses
import sys
import time

from mjgait import config as cfg
from mjgait.design import constraints as cs
from mjgait.design import continuation
from mjgait.design import gait as gt
from mjgait.physics import model as md
from mjgait.design import optimise as op
from mjgait.design import solution
from mjgait.design import trajectory as tj

J_STAR = {0.5: 130.3, 0.6: 231.4, 0.7: 368.5, 0.8: 544.4, 0.9: 764.3, 1.0: 1033.3, 1.1: 1357.8,
          1.2: 1745.3, 1.3: 2200.5, 1.4: 2726.9}  # N²·m²·s, issue 9


def main(degree: int = 6, foot_radius: float | None = None) -> None:
    base = cfg.load("rabbit-free")
    base = dataclasses.replace(base, optimiser=dataclasses.replace(base.optimiser, degree=degree))
    if foot_radius is not None:
        base = dataclasses.replace(base, robot=dataclasses.replace(base.robot,
                                                                   foot_radius=foot_radius))
    print(f"rabbit-free, degree {degree}, foot radius {base.robot.foot_radius:g} m")
    model = md.build(base.robot)
    order = [1.0, 1.1, 1.2, 1.3, 1.4, 0.9, 0.8, 0.7, 0.6, 0.5]
    solved, total = {}, 0.0
    print(f"{'v m/s':>6} {'J':>9} {'J*':>8} {'J/J*':>7} {'met':>5} {'wall s':>7}  start")
    for v in order:
        config = continuation.at_speed(base, v)
        neighbour = min(solved, key=lambda u: abs(u - v)) if solved else None
        start = time.perf_counter()
        result = op.optimise(config) if neighbour is None else op.refine(config, solved[neighbour])
        wall = time.perf_counter() - start
        total += wall
        solved[v] = result.x
        gait = gt.from_solution(model, tj.of_config(config), config.problem, result.x)
        worst = solution.check(model, config.problem, config.optimiser.formulation, gait)
        J = float(cs.cost(gait.t, gait.tau))
        origin = "both levels" if neighbour is None else f"warm from {neighbour:.1f} m/s"
        print(f"{v:6.1f} {J:9.1f} {J_STAR[v]:8.1f} {J / J_STAR[v]:7.4f} "
              f"{str(cs.feasible(worst)):>5} {wall:7.2f}  {origin}", flush=True)
    print(f"total optimiser wall time for {len(order)} gaits: {total:.2f} s")


if __name__ == "__main__":
    main(*(int(a) if i == 0 else float(a) for i, a in enumerate(sys.argv[1:])))
