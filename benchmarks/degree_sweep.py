"""How close is the polynomial gait to the free-trajectory optimum? `python benchmarks/degree_sweep.py [CONFIG]`

Solves the problem at degree 4 (its config's stages), then raises the degree step by step, each
solve (level 2 only) warm-started from the previous optimum re-expressed exactly in the finer
basis (`trajectory.elevate`). J must fall monotonically and level off: the limit estimates the
free-trajectory optimum J* of the same problem (issue 2 quotes J* ≈ 1823 N²·m²·s from direct
collocation for Table 4's boundary; issue 9 J* = 1033.3 for `rabbit-free`).
"""

from __future__ import annotations

import dataclasses
import sys

from mjgait import config as cfg
from mjgait.design import constraints as cs
from mjgait.design import gait as gt
from mjgait.physics import model as md
from mjgait.design import optimise as op
from mjgait.design import solution
from mjgait.design import trajectory as tj

DEGREES = (4, 5, 6, 8, 10)


def main(name: str = "rabbit") -> None:
    config = cfg.load(name)
    model = md.build(config.robot)
    lay, x, previous = None, None, None
    print(f"{'degree':>6} {'variables':>9} {'J [N²·m²·s]':>12} {'dense J':>10} "
          f"{'worst violation':>15} {'wall s':>7}")
    for degree in DEGREES:
        opt = dataclasses.replace(config.optimiser, degree=degree)
        if x is not None:
            lay, x = tj.elevate(lay, config.problem, x, degree)
            opt = dataclasses.replace(opt, stages=(dataclasses.replace(
                op.local_stage(config), starts=1, maxiter=500),))
        result = op.optimise(dataclasses.replace(config, optimiser=opt), x0=x)
        lay, x = tj.layout(opt.formulation, degree, config.problem.boundary), result.x
        gait = gt.from_solution(model, lay, config.problem, x)
        worst = solution.check(model, config.problem, lay.formulation, gait)
        dense = float(cs.cost(gait.t, gait.tau))
        print(f"{degree:6d} {lay.size:9d} {result.J:12.3f} {dense:10.3f} "
              f"{max(c['violation'] for c in worst.values()):15.3g} {result.wall_time:7.1f}")
        if previous is not None and result.J > previous + 1e-6:
            print("  J rose with the degree: level 2 did not converge", file=sys.stderr)
        previous = result.J


if __name__ == "__main__":
    main(*sys.argv[1:])
