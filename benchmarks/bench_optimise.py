"""Optimiser and dynamics throughput: `python benchmarks/bench_optimise.py [CONFIG]`.

Prints the default optimisation's wall time, function evaluations per stage, J and the worst
constraint values, then batched M, C, G evaluations per second.
Targets (issue 2, 2-core machine): optimise < 10 s; batched M, C, G ≥ 10⁶ states/s.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from mjgait import config as cfg
from mjgait import gait as gt
from mjgait import model as md
from mjgait import optimise as op
from mjgait import solution
from mjgait import trajectory as tj


def bench_optimise(config: cfg.Config) -> None:
    start = time.perf_counter()
    result = op.optimise(config)
    wall = time.perf_counter() - start
    model = md.build(config.robot)
    lay = tj.layout(config.optimiser.formulation, config.optimiser.degree)
    gait = gt.from_solution(model, lay, config.problem, result.x)
    worst = solution.check(model, config.problem, lay.formulation, gait)
    print(f"optimise {config.name}: {wall:.2f} s wall (target < 10 s)")
    for s in result.stages:
        print(f"  {s.method:24s} nfev {s.nfev:6d}  iterations {s.nit:4d}  "
              f"J {s.J:10.3f}  worst violation {s.max_violation:.3g}  {s.wall_time:.2f} s")
    print(f"  J (dense gait) = {float(np.trapezoid(np.sum(gait.tau**2, 1), gait.t)):.3f} N²·m²·s")
    for name, c in worst.items():
        print(f"  {name:24s} {c['value']:12.5g} {c['unit']:6s} violation {c['violation']:.3g}")


def bench_dynamics(config: cfg.Config, batch: int = 100_000, repeats: int = 5) -> None:
    model = md.build(config.robot)
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1, 1, (batch, 5)), rng.uniform(-3, 3, (batch, 5))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        md.mass_matrix(model, q)
        md.coriolis(model, q, dq)
        md.gravity(model, q)
        best = min(best, time.perf_counter() - start)
    print(f"batched M, C, G: {batch / best:,.0f} states/s (batch {batch}, best of {repeats}; "
          "target ≥ 1,000,000)")
    start = time.perf_counter()
    md.mass_matrix(model, q)
    md.bias(model, q, dq)
    print(f"batched M and C q̇ + G: {batch / (time.perf_counter() - start):,.0f} states/s")


if __name__ == "__main__":
    config = cfg.load(sys.argv[1] if len(sys.argv) > 1 else "rabbit")
    bench_optimise(config)
    bench_dynamics(config)
